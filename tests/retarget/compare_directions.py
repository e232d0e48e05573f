#!/usr/bin/env python3
"""Compares a walk retargeted onto a rig with the walk on the mannequin it came from, from the
joint file `stride synth --character RIG --joints FILE` writes (the rig's mapped bones and the
mannequin's joints at the same frames): the world direction of every mapped limb segment (thigh,
shank, foot, upper arm, forearm, spine, neck) must stay within BOUND degrees on average.
A foot is compared by its turn from its own flat pose: the ankle-to-toe line of two skeletons slopes
differently when the sole is flat (CMU's about -20 degrees, Blender's metarig about -8), and the
rig's sole is to be flat where the mannequin's is, so each foot's pitch is taken from its own flat
pitch (`flat_foot_pitch_deg` of the file) before the angle is measured; its world angle is printed
beside it.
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
flat = rig.get("flat_foot_pitch_deg")


def from_flat(d, pitch_deg):
    """d with its pitch measured from a flat foot's (heading kept)."""
    h = math.hypot(d[0], d[2])
    p = math.atan2(d[1], h) - math.radians(pitch_deg)
    return [d[0] / h * math.cos(p), math.sin(p), d[2] / h * math.cos(p)]


def angle(r, m):
    dot = sum(x * y for x, y in zip(r, m)) / (math.dist(r, [0, 0, 0]) * math.dist(m, [0, 0, 0]))
    return math.degrees(math.acos(max(-1.0, min(1.0, dot))))


worst = 0.0
ok = True
for seg, (a, b) in segments.items():
    if a not in names or b not in names:
        print(f"  {seg}: not mapped on the rig")
        continue
    is_foot = seg.endswith("foot") and flat is not None
    side = 1 if seg.startswith("right") else 0
    angles, world = [], []
    for k in range(len(rig["frames"])):
        r = [q - p for p, q in zip(rig["joints"][names[a]][k], rig["joints"][names[b]][k])]
        m = [q - p for p, q in zip(man["joints"][a][k], man["joints"][b][k])]
        world.append(angle(r, m))
        if is_foot:
            r, m = from_flat(r, flat["rig"][side]), from_flat(m, flat["mannequin"][side])
        angles.append(angle(r, m))
    mean = sum(angles) / len(angles)
    worst = max(worst, mean)
    note = f" (from flat; in world {sum(world) / len(world):5.2f} deg)" if is_foot else ""
    print(f"  {seg:16s} mean {mean:5.2f} deg, max {max(angles):5.2f} deg{note}")
    ok = ok and mean <= bound
print(f"worst segment mean {worst:.2f} deg (bound {bound:g})")
sys.exit(0 if ok else 1)
