#!/usr/bin/env python3
"""Compares a walk retargeted onto a rig with the walk on the mannequin it came from, from the
joint file `stride synth --character RIG --joints FILE` writes (the rig's mapped bones and the
mannequin's joints at the same frames): the world direction of every mapped limb segment (thigh,
shank, foot, upper arm, forearm, spine, neck) must stay within BOUND degrees on average.
A foot is compared by its turn from its own flat pose: the ankle-to-toe line of two skeletons slopes
differently when the sole is flat (CMU's about -20 degrees, Blender's metarig about -8), and the
rig's sole is to be flat where the mannequin's is, so each foot's pitch is taken from its own flat
pitch (`flat_foot_pitch_deg` of the file) before the angle is measured; its world angle is printed
beside it. The pitch is taken off in the foot's own plane of flexion (the plane of the shank and
the foot, turned toward the shank), not about the world's vertical: a foot pointing nearly
straight down at push-off has no well-defined heading, and turning it up in the vertical plane of
that heading turned a constant rest offset of 13.6 degrees into 31.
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


def from_flat(d, shank, pitch_deg):
    """Foot direction d with its pitch measured from a flat foot's: turned by -pitch_deg (a flat
    foot slopes down, pitch < 0) toward the shank's upward direction, in the plane of the two."""
    n = math.dist(d, [0, 0, 0])
    f = [x / n for x in d]
    up = [-x for x in shank]
    along = sum(x * y for x, y in zip(up, f))
    u = [x - along * y for x, y in zip(up, f)]
    un = math.dist(u, [0, 0, 0])
    if un < 1e-9:
        return f
    u = [x / un for x in u]
    t = -math.radians(pitch_deg)
    return [math.cos(t) * x + math.sin(t) * y for x, y in zip(f, u)]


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
            knee = a.replace("Foot", "Leg")
            rs = [q - p for p, q in zip(rig["joints"][names[knee]][k], rig["joints"][names[a]][k])]
            ms = [q - p for p, q in zip(man["joints"][knee][k], man["joints"][a][k])]
            r, m = from_flat(r, rs, flat["rig"][side]), from_flat(m, ms, flat["mannequin"][side])
        angles.append(angle(r, m))
    mean = sum(angles) / len(angles)
    worst = max(worst, mean)
    note = f" (from flat; in world {sum(world) / len(world):5.2f} deg)" if is_foot else ""
    print(f"  {seg:16s} mean {mean:5.2f} deg, max {max(angles):5.2f} deg{note}")
    ok = ok and mean <= bound
print(f"worst segment mean {worst:.2f} deg (bound {bound:g})")
sys.exit(0 if ok else 1)
