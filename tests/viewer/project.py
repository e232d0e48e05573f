#!/usr/bin/env python3
"""Screen position (pixels) of a ground point (x, z), or the centre of a widget, from a viewer
state dump. usage: project.py STATE.json ground X Z | widget NAME [FRACTION_X] |
       slider NAME VALUE MIN MAX FRAME_WIDTH"""
import json
import sys

s = json.load(open(sys.argv[1]))
if sys.argv[2] == "ground":
    x, z = float(sys.argv[3]), float(sys.argv[4])
    m = s["view_proj"]  # column-major
    p = (x, 0.0, z, 1.0)
    c = [sum(m[col * 4 + row] * p[col] for col in range(4)) for row in range(4)]
    v = s["view"]
    sx = v[0] + (c[0] / c[3] * 0.5 + 0.5) * (v[2] - v[0])
    sy = v[1] + (1.0 - (c[1] / c[3] * 0.5 + 0.5)) * (v[3] - v[1])
    print(int(round(sx)), int(round(sy)))
elif sys.argv[2] == "slider":
    # ImGui 1.86 SliderInt: inside a 2 px grab padding, the grab (>= 10 px) travels over the
    # frame's width minus itself.
    r = s["widgets"][sys.argv[3]]
    value, lo, hi, frame = (float(a) for a in sys.argv[4:8])
    inner = frame - 4.0
    grab = max(inner / (hi - lo + 1), 10.0)
    t = (value - lo) / (hi - lo)
    print(int(round(r[0] + 2.0 + grab / 2 + t * (inner - grab))), int(round(0.5 * (r[1] + r[3]))))
else:
    r = s["widgets"][sys.argv[3]]
    f = float(sys.argv[4]) if len(sys.argv) > 4 else 0.5
    print(int(round(r[0] + f * (r[2] - r[0]))), int(round(0.5 * (r[1] + r[3]))))
