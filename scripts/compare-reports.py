#!/usr/bin/env python3
# Compares two calibration documents (bench report --format json) with the fields that differ
# between any two runs left out: times, ids, the station id and the software version. A
# restructuring of the code must leave the rest identical. Usage: compare-reports.py A.json B.json
import json, sys
VOLATILE = {"issued", "created_at", "started", "ended", "uuid", "station", "software", "software_version", "issued_at"}
def norm(x):
    if isinstance(x, dict):
        return {k: ("<v>" if k in VOLATILE else norm(v)) for k, v in x.items()}
    if isinstance(x, list):
        return [norm(v) for v in x]
    return x
a = norm(json.load(open(sys.argv[1]))); b = norm(json.load(open(sys.argv[2])))
if a == b:
    print("identical (volatile fields aside):", sys.argv[2]); sys.exit(0)
def diff(x, y, path=""):
    if type(x) != type(y): print("DIFF", path, x, y); return
    if isinstance(x, dict):
        for k in set(x) | set(y): diff(x.get(k), y.get(k), path + "." + k)
    elif isinstance(x, list):
        if len(x) != len(y): print("DIFF len", path, len(x), len(y))
        for i, (p, q) in enumerate(zip(x, y)): diff(p, q, f"{path}[{i}]")
    elif x != y: print("DIFF", path, x, y)
diff(a, b); sys.exit(1)
