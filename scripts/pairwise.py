#!/usr/bin/env python3
"""Pairwise joint-success actions from eval episodes.csv files.

usage: scripts/pairwise.py A B out/eval-*/episodes.csv
Prints, per world, SR of methods A and B, and over the episodes both solve
(pooled over the files given, e.g. two seeds) mean actions of each and B/A.
"""
import csv, sys
from collections import defaultdict

a, b, files = sys.argv[1], sys.argv[2], sys.argv[3:]
rows = defaultdict(dict)   # (world, file, episode) -> method -> (success, primitives)
for f in files:
    for r in csv.DictReader(open(f)):
        rows[(r["world"], f, r["episode"])][r["method"]] = (r["outcome"] == "Success", int(r["primitives"]))
worlds = sorted({k[0] for k in rows})
for w in worlds:
    eps = [v for k, v in rows.items() if k[0] == w and a in v and b in v]
    sa = sum(v[a][0] for v in eps) / max(len(eps), 1)
    sb = sum(v[b][0] for v in eps) / max(len(eps), 1)
    joint = [v for v in eps if v[a][0] and v[b][0]]
    ma = sum(v[a][1] for v in joint) / max(len(joint), 1)
    mb = sum(v[b][1] for v in joint) / max(len(joint), 1)
    print(f"{w}: {len(eps)} episodes, SR {a} {sa:.3f} {b} {sb:.3f}; {len(joint)} joint: actions {a} {ma:.1f} {b} {mb:.1f}, {b}/{a} = {mb / max(ma, 1e-9):.3f}")
