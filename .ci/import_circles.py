#!/usr/bin/env python3
# The import circles among src/ files: each strongly connected set of files that name each other
# through crate:: or super:: paths (Tarjan). `python3 .ci/import_circles.py` prints what is left;
# it exits 1 when there is one (CI runs it: the house has none).
import os,re,sys
root=sys.argv[1] if len(sys.argv)>1 else 'src'
mods={}  # module path tuple -> file
for d,_,fs in os.walk(root):
    for f in fs:
        if not f.endswith('.rs'): continue
        p=os.path.join(d,f); rel=os.path.relpath(p,root)[:-3].split(os.sep)
        if rel[-1] in ('mod','lib','main'): rel=rel[:-1]
        mods[tuple(rel)]=p
# #[path] test files: skip resolution subtleties
def resolve(parts):
    for k in range(len(parts),0,-1):
        if tuple(parts[:k]) in mods: return tuple(parts[:k])
    return None
edges={m:set() for m in mods}
for m,p in mods.items():
    s=open(p).read()
    s=re.sub(r'//[^\n]*','',s)
    cur=list(m) if not p.endswith(('mod.rs','lib.rs')) else list(m)
    # module of this file: for foo.rs, self = m; super = m[:-1]
    for mt in re.finditer(r'\b(crate|super|self)((?:::\w+)+)',s):
        head=mt.group(1); tail=[x for x in mt.group(2).split('::') if x]
        if head=='crate': base=[]
        elif head=='self': base=list(m)
        else:
            base=list(m); 
            while tail and tail[0]=='super': tail=tail[1:]; base=base[:-1]
            base=base[:-1]
        # handle super::super
        parts=base+tail
        r=resolve(parts)
        if r and r!=m: edges[m].add(r)
    # use super::{a, b} groups
    for mt in re.finditer(r'\buse (crate|super)::\{([^}]*)\}',s):
        base=[] if mt.group(1)=='crate' else list(m)[:-1]
        for item in mt.group(2).split(','):
            item=item.strip().split('::')
            r=resolve(base+[x.strip() for x in item if x.strip()])
            if r and r!=m: edges[m].add(r)
# drop edges to ancestors that are only `mod` containers? keep all.
# tarjan
idx={};low={};st=[];on=set();sccs=[];c=[0]
sys.setrecursionlimit(10000)
def sc(v):
    idx[v]=low[v]=c[0];c[0]+=1;st.append(v);on.add(v)
    for w in edges[v]:
        if w not in idx: sc(w);low[v]=min(low[v],low[w])
        elif w in on: low[v]=min(low[v],idx[w])
    if low[v]==idx[v]:
        comp=[]
        while True:
            w=st.pop();on.discard(w);comp.append(w)
            if w==v:break
        sccs.append(comp)
for v in edges:
    if v not in idx: sc(v)
circles=[c for c in sccs if len(c)>1]
for comp in circles:
    print(len(comp), sorted('/'.join(x) or 'lib' for x in comp))
sys.exit(1 if circles else 0)
