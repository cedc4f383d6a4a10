#!/usr/bin/env python3
# The size limits: no source file over 1,000 lines and no function over 100.
# `python3 .ci/sizes.py` prints each one over and exits 1 if there is any.
import os, re, sys

root = sys.argv[1] if len(sys.argv) > 1 else 'src'
over = []
for d, _, fs in os.walk(root):
    for f in sorted(fs):
        if not f.endswith('.rs'):
            continue
        p = os.path.join(d, f)
        lines = open(p).read().split('\n')
        if len(lines) > 1000:
            over.append(f'{p}: {len(lines)} lines (at most 1000)')
        for i, line in enumerate(lines):
            m = re.match(r'^(\s*)(pub(\([^)]*\))? )?(const )?(async )?(unsafe )?fn (\w+)', line)
            if not m or line.rstrip().endswith(';'):
                continue
            indent = m.group(1)
            j = i + 1
            # The function ends at the first closing brace at its own indentation.
            while j < len(lines) and lines[j] != indent + '}':
                j += 1
            if j - i + 1 > 100:
                over.append(f'{p}:{i + 1}: fn {m.group(7)} is {j - i + 1} lines (at most 100)')
for o in over:
    print(o)
sys.exit(1 if over else 0)
