#!/usr/bin/env python3
"""Compares a walk retargeted onto a rig with the walk on the mannequin it came from, from the
joint file `stride synth --character RIG --joints FILE` writes (the rig's mapped bones and the
mannequin's joints at the same frames): the world direction of every mapped limb segment (thigh,
shank, foot, upper arm, forearm, spine, neck) must stay within BOUND degrees on average.
usage: compare_directions.py JOINTS.json [BOUND_DEG]"""
import json
import math
import sys

rig = json.load(open(sys.argv[1]))
man = {"joints": rig["mannequin_joints"]}
bound = float(sys.argv[2]) if len(sys.argv) > 2 else 10.0
names = rig["stride_joints"]
segments = {"thigh": ("LeftUpLeg", "LeftLeg"), "shank": ("LeftLeg", "LeftFoot"),
            "foot": ("LeftFoot", "LeftToeBase"), "upper arm": ("LeftArm", "LeftForeArm"),
            "forearm": ("LeftForeArm", "LeftHand"), "spine": ("Hips", "Neck"),
            "neck": ("Neck", "Head")}
for side in ("Right",):
    for k, (a, b) in list(segments.items()):
        if a.startswith("Left") or b.startswith("Left"):
            segments["right " + k] = (a.replace("Left", side), b.replace("Left", side))
worst = 0.0
ok = True
for seg, (a, b) in segments.items():
    if a not in names or b not in names:
        print(f"  {seg}: not mapped on the rig")
        continue
    angles = []
    for k in range(len(rig["frames"])):
        r = [q - p for p, q in zip(rig["joints"][names[a]][k], rig["joints"][names[b]][k])]
        m = [q - p for p, q in zip(man["joints"][a][k], man["joints"][b][k])]
        dot = sum(x * y for x, y in zip(r, m)) / (math.dist(r, [0, 0, 0]) * math.dist(m, [0, 0, 0]))
        angles.append(math.degrees(math.acos(max(-1.0, min(1.0, dot)))))
    mean = sum(angles) / len(angles)
    worst = max(worst, mean)
    print(f"  {seg:16s} mean {mean:5.2f} deg, max {max(angles):5.2f} deg")
    ok = ok and mean <= bound
print(f"worst segment mean {worst:.2f} deg (bound {bound:g})")
sys.exit(0 if ok else 1)
