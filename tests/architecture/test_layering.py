#!/usr/bin/python3
"""The project's dependency rules, read from CMake's own target graph (cmake --graphviz).

Configures the source tree into a temporary folder (libraries and the program only), reads
every link edge between our targets and checks the rules of docs/architecture.md: dependencies
point one way, no driver library reaches a simulator, the calibration library uses nothing of
ours, and the application's parts sit where they should.
"""

import argparse
import re
import subprocess
import sys
import tempfile
from pathlib import Path

EDGE = re.compile(r'^\s*"(node\d+)" -> "(node\d+)".*//\s*(\S+) -> (\S+)\s*$')

# Who may use whom, directly or not (every other target of ours is forbidden). Third-party
# targets (Eigen, Boost, libmodbus, ...) are not ours and not checked.
ALLOWED = {
    "hb_common": set(),
    "hb_calib": set(),
    "hb_db": set(),
    "hb_db_pg": {"hb_db"},
    "hb_instruments": set(),
    "hb_modbus_protocol": {"hb_instruments"},
    "hb_hmr2300_protocol": {"hb_instruments", "hb_common"},
    "hb_modbus": {"hb_modbus_protocol", "hb_instruments", "hb_common"},
    "hb_hmr2300": {"hb_hmr2300_protocol", "hb_instruments", "hb_common"},
    "hb_sim": {"hb_instruments", "hb_common"},
    "hb_sim_servers": {"hb_sim", "hb_instruments", "hb_common", "hb_modbus_protocol",
                       "hb_hmr2300_protocol"},
    "hb_sequencer": {"hb_instruments", "hb_calib", "hb_common"},
}
DRIVERS = {"hb_modbus", "hb_hmr2300"}
SIMULATORS = {"hb_sim", "hb_sim_servers"}


def graph(source_dir: str) -> dict:
    with tempfile.TemporaryDirectory(prefix="hb-layering-") as tmp:
        dot = Path(tmp) / "deps.dot"
        subprocess.run(["cmake", "-S", source_dir, "-B", tmp, "-G", "Ninja",
                        "-DHB_BUILD_TESTS=OFF", "-DHB_BUILD_BENCHMARKS=OFF",
                        f"--graphviz={dot}"],
                       check=True, stdout=subprocess.DEVNULL)
        edges = {}
        for line in dot.read_text().splitlines():
            m = EDGE.match(line)
            if m:
                edges.setdefault(m.group(3), set()).add(m.group(4))
        return edges


def reach(edges: dict, start: str) -> set:
    seen, todo = set(), [start]
    while todo:
        for d in edges.get(todo.pop(), ()):
            if d not in seen:
                seen.add(d)
                todo.append(d)
    return seen


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--source-dir", required=True)
    args = parser.parse_args()
    edges = graph(args.source_dir)
    ours = {t for t in set(edges) | {d for ds in edges.values() for d in ds} if t.startswith("hb_")}
    failures = []
    for target, allowed in ALLOWED.items():
        if target not in ours:
            failures.append(f"{target}: not in the build graph (renamed? update this test)")
            continue
        used = {t for t in reach(edges, target) if t in ours}
        for bad in sorted(used - allowed):
            failures.append(f"{target} must not depend on {bad}")
    for driver in DRIVERS:
        for sim in sorted(reach(edges, driver) & SIMULATORS):
            failures.append(f"driver {driver} links the simulator {sim}")
    # The program is a thin CLI over the application library, and the station (hb_server) is
    # one more front end on it: it reaches the instruments, the store and the sequencer only
    # through hb_bench, as the command line does.
    if "hb_bench" not in edges.get("bench", set()):
        failures.append("bench does not link hb_bench")
    for lib in sorted(edges.get("bench", set()) & ours - {"hb_bench", "hb_server"}):
        failures.append(f"bench links {lib} directly; it goes through hb_bench")
    if "hb_server" in ours:
        for lib in sorted(edges.get("hb_server", set()) & ours - {"hb_bench", "hb_common"}):
            failures.append(f"hb_server links {lib} directly; it goes through hb_bench")
    for f in failures:
        print("layering:", f)
    print(f"layering: {len(ours)} targets of ours, {sum(len(v) for v in edges.values())} edges, "
          f"{len(failures)} violation(s)")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
