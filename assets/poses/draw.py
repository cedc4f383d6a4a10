"""Draw the six accelerometer poses: the unit as a box on the table with its body axes, the
named axis pointing up. Writes pose_px.svg … pose_mz.svg and, with ImageMagick, the PNGs the
wizard embeds.  Run: python3 assets/poses/draw.py   (from the repository root or here)."""
import math
import os
import subprocess

HERE = os.path.dirname(os.path.abspath(__file__))
W, H = 240, 170
# Body half-sizes: a flat board, longest along x; its +z face is green.
HX, HY, HZ = 1.0, 0.65, 0.28
COLOURS = {"x": "#d9453a", "y": "#3aa655", "z": "#3a6fd9"}


def rot_to(pose):
    """Body-to-world rotation putting the pose's axis up (world z), columns = body axes in world."""
    sign = 1 if pose[0] == "+" else -1
    axis = pose[1]
    # Chosen so that another body axis lies along world x, which reads well in the view.
    if axis == "z":
        cols = {"x": (1, 0, 0), "y": (0, sign, 0), "z": (0, 0, sign)}
    elif axis == "x":
        cols = {"x": (0, 0, sign), "y": (0, 1, 0), "z": (-sign, 0, 0)}
    else:
        cols = {"x": (1, 0, 0), "y": (0, 0, sign), "z": (0, -sign, 0)}
    return cols


def apply(cols, v):
    return tuple(sum(cols[a][i] * c for a, c in zip("xyz", v)) for i in range(3))


def project(p):
    x, y, z = p
    # A view from the front-right, a little above.
    az, el = math.radians(35), math.radians(25)
    u = x * math.cos(az) - y * math.sin(az)
    d = x * math.sin(az) + y * math.cos(az)
    v = z * math.cos(el) - d * math.sin(el)
    depth = -d * math.cos(el) - z * math.sin(el)
    s = 40
    return (W * 0.42 + u * s, H * 0.50 - v * s, depth)


def box_faces(cols, centre, half):
    faces = []
    for axis, k in zip("xyz", range(3)):
        for sgn in (1, -1):
            corners = []
            others = [i for i in range(3) if i != k]
            for a, b in ((1, 1), (1, -1), (-1, -1), (-1, 1)):
                v = [0.0, 0.0, 0.0]
                v[k] = sgn * half[k]
                v[others[0]] = a * half[others[0]]
                v[others[1]] = b * half[others[1]]
                body = tuple(centre[i] + v[i] for i in range(3))
                corners.append(apply(cols, body))
            normal = apply(cols, tuple(sgn if i == k else 0 for i in range(3)))
            faces.append((axis, sgn, corners, normal))
    return faces


def visible(normal):
    # The view direction (towards the viewer) in world coordinates.
    az, el = math.radians(35), math.radians(25)
    view = (math.sin(az) * math.cos(el), math.cos(az) * math.cos(el), math.sin(el))
    return sum(n * v for n, v in zip(normal, view)) > 1e-9


def polygon(points, fill, stroke="#222", width=1.2):
    pts = " ".join(f"{x:.1f},{y:.1f}" for x, y, _ in points)
    return f'<polygon points="{pts}" fill="{fill}" stroke="{stroke}" stroke-width="{width}"/>'


def arrow(a, b, colour, label):
    (x0, y0, _), (x1, y1, _) = project(a), project(b)
    ang = math.atan2(y1 - y0, x1 - x0)
    head = [(x1, y1), (x1 - 9 * math.cos(ang - 0.4), y1 - 9 * math.sin(ang - 0.4)),
            (x1 - 9 * math.cos(ang + 0.4), y1 - 9 * math.sin(ang + 0.4))]
    hp = " ".join(f"{x:.1f},{y:.1f}" for x, y in head)
    lx, ly = x1 + 9 * math.cos(ang), y1 + 9 * math.sin(ang)
    return (f'<line x1="{x0:.1f}" y1="{y0:.1f}" x2="{x1:.1f}" y2="{y1:.1f}" stroke="{colour}" stroke-width="3"/>'
            f'<polygon points="{hp}" fill="{colour}"/>'
            f'<text x="{lx:.1f}" y="{ly + 5:.1f}" font-family="DejaVu Sans" font-size="15" font-weight="bold" '
            f'fill="{colour}" text-anchor="middle">{label}</text>')


def draw(pose):
    cols = rot_to(pose)
    half = (HX, HY, HZ)
    up_half = abs(apply(cols, half)[2])
    lift = (0.0, 0.0, 0.0)
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}">']
    # The table top under the unit.
    table = [project((x, y, -up_half)) for x, y in ((2.4, 1.8), (2.4, -1.8), (-2.4, -1.8), (-2.4, 1.8))]
    out.append(polygon(table, "#c9c4b8", "#8c8678"))
    faces = box_faces(cols, lift, half)
    shapes = []
    for axis, sgn, corners, normal in faces:
        if not visible(normal):
            continue
        pts = [project(c) for c in corners]
        depth = sum(p[2] for p in pts) / 4
        shade = 0.75 + 0.25 * max(0.0, normal[2])
        base = (70, 78, 92) if (axis, sgn) != ("z", 1) else (52, 110, 70)
        fill = "#%02x%02x%02x" % tuple(int(c * shade) for c in base)
        shapes.append((depth, polygon(pts, fill)))
    for _, s in sorted(shapes, key=lambda t: -t[0]):
        out.append(s)
    # The body axes from the centre of the top face outwards.
    for a in "xyz":
        tip = tuple(1.45 * c for c in cols[a])
        out.append(arrow((0, 0, 0), tip, COLOURS[a], a))
    out.append(f'<text x="{W - 8}" y="22" font-family="DejaVu Sans" font-size="18" font-weight="bold" '
               f'fill="#111" text-anchor="end">{pose} up</text>')
    out.append("</svg>")
    return "\n".join(out)


for pose in ["+x", "-x", "+y", "-y", "+z", "-z"]:
    name = "pose_" + ("p" if pose[0] == "+" else "m") + pose[1]
    svg = os.path.join(HERE, name + ".svg")
    with open(svg, "w") as f:
        f.write(draw(pose) + "\n")
    subprocess.run(["convert", "-background", "none", svg, os.path.join(HERE, name + ".png")], check=True)
