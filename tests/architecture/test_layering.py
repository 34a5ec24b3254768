#!/usr/bin/python3
"""The project's dependency rules (docs/architecture.md), checked on links and on includes.

One table, RULES, says for every target of ours which files it is made of, which headers it
owns, which targets of ours it may use (directly or not) and, for the front ends, which
targets it may link directly and which headers of others it may include. Both checks read it:

  links     CMake's own target graph (cmake --graphviz, the source tree configured into a
            temporary folder): every target of ours reaches only the targets it may use, no
            driver reaches a simulator, a front end links only what it may link, every target
            of the table is in the graph and every target of ours in the graph has a rule.
  includes  every `#include "hb/..."` of every file of a target names a header that the target
            owns or that a target it may use owns (and, for a front end, one it may include);
            a header nobody owns is a violation too. A local include ("api.hpp") must be a file
            of the same target. Every source and header of the product folders belongs to
            exactly one target, and every .cpp CMake compiles into a target of ours is in
            that target's files.

Prints one line per violation, then a summary; exit status 1 on any violation.

--plant checks the checker: it copies the source tree to a temporary folder, plants an
include the rules forbid in the station (hb_server) and one in the analysis, and asserts the
check reports exactly those two on top of what it reports on the unplanted copy; then it
plants a link from a driver to a simulator and asserts exactly the two link violations that
follow. It passes whatever the tree's own violations are (Architecture.Layering reports them).
"""

import argparse
import fnmatch
import json
import re
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

# --------------------------------------------------------------------------------------------
# The rules, written once.


@dataclass(frozen=True)
class Rule:
    # Its files, as globs relative to the source folder; a glob starting with "!" takes files
    # out again. A header under an include/ folder is a public header: the target owns the
    # include path after include/ (instruments/include/hb/sim/faults.hpp owns
    # "hb/sim/faults.hpp").
    files: tuple
    # The targets of ours it may use, directly or not; every other target of ours is forbidden.
    uses: frozenset = frozenset()
    # When set: the only targets of ours it may link directly.
    links: frozenset = None
    # When set: the only headers of other targets it may include (globs of include paths).
    includes: tuple = None
    # "driver", "simulator" or "front end".
    role: str = ""


def _set(*names):
    return frozenset(names)


# Below the application: the parts hb_app may use, and through it the front ends.
_BELOW_APP = _set("hb_common", "hb_calib", "hb_db", "hb_db_pg", "hb_instruments",
                  "hb_modbus_protocol", "hb_hmr2300_protocol", "hb_modbus", "hb_hmr2300",
                  "hb_scpi_protocol", "hb_scpi", "hb_cage",
                  "hb_sim", "hb_sim_servers", "hb_sequencer", "hb_analysis", "hb_report")

# What a front end may include of the application: its public interfaces, and of the store
# only the reader interface, never the store itself, the central store, an instrument,
# driver or simulator.
_APP_INTERFACES = ("hb/app/*", "hb/report/*", "hb/analysis/*", "hb/common/*",
                   "hb/calib/names.hpp", "hb/calib/types.hpp", "hb/sequencer/*",
                   "hb/db/reader.hpp", "hb/db/records.hpp")

_CPP = ("*.cpp", "*.hpp")


def _under(folder, patterns=_CPP):
    return tuple(f"{folder}/{p}" for p in patterns)


RULES = {
    "hb_common": Rule(
        files=_under("common/include/hb/common") + _under("common/src")),
    "hb_calib": Rule(
        files=_under("calib/include/hb/calib") + _under("calib/src")),
    # hb_common for the run's shared words (statuses, event kinds) and the one file lock
    # (hb/common/file_lock.hpp) the run lease shares with the instrument lease, so both recheck
    # the file under the name after locking.
    "hb_db": Rule(
        files=_under("db/include/hb/db") + _under("db/src"),
        uses=_set("hb_common")),
    "hb_db_pg": Rule(
        files=_under("db/pg/include/hb/db/pg") + _under("db/pg/src"),
        uses=_set("hb_db", "hb_common")),
    "hb_instruments": Rule(
        files=_under("instruments/include/hb/instruments") + _under("instruments/src")),
    "hb_modbus_protocol": Rule(
        files=("instruments/include/hb/modbus/register_map.hpp",
               "instruments/include/hb/modbus/packing.hpp",
               "instruments/include/hb/modbus/decode.hpp",
               "instruments/include/hb/modbus/chamber_map.hpp"),
        uses=_set("hb_instruments")),
    "hb_hmr2300_protocol": Rule(
        files=("instruments/include/hb/hmr2300/protocol.hpp",
               "instruments/include/hb/hmr2300/frame_parser.hpp",
               "instruments/src/hmr2300/protocol.cpp",
               "instruments/src/hmr2300/frame_parser.cpp"),
        uses=_set("hb_instruments", "hb_common")),
    "hb_modbus": Rule(
        files=("instruments/include/hb/modbus/endpoint.hpp",
               "instruments/include/hb/modbus/connection.hpp",
               "instruments/include/hb/modbus/coil_controller.hpp",
               "instruments/include/hb/modbus/chamber.hpp")
        + _under("instruments/src/modbus"),
        uses=_set("hb_modbus_protocol", "hb_instruments", "hb_common"),
        role="driver"),
    "hb_hmr2300": Rule(
        files=("instruments/include/hb/hmr2300/hmr2300.hpp",
               "instruments/src/hmr2300/hmr2300.cpp"),
        uses=_set("hb_hmr2300_protocol", "hb_instruments", "hb_common"),
        role="driver"),
    "hb_scpi_protocol": Rule(
        files=("instruments/include/hb/scpi/protocol.hpp", "instruments/src/scpi/protocol.cpp"),
        uses=_set("hb_instruments")),
    "hb_scpi": Rule(
        files=("instruments/include/hb/scpi/endpoint.hpp",
               "instruments/include/hb/scpi/session.hpp",
               "instruments/include/hb/scpi/instruments.hpp",
               "instruments/src/scpi/endpoint.cpp",
               "instruments/src/scpi/session.cpp",
               "instruments/src/scpi/instruments.cpp"),
        uses=_set("hb_scpi_protocol", "hb_instruments", "hb_common"),
        role="driver"),
    # The coil system of three supplies: on the supply interface, neither a driver nor a
    # simulator, so both the SCPI supplies and the simulated ones sit under it.
    "hb_cage": Rule(
        files=_under("cage/include/hb/cage") + _under("cage/src"),
        uses=_set("hb_instruments", "hb_common")),
    "hb_sim": Rule(
        files=("instruments/include/hb/sim/*.hpp",
               "!instruments/include/hb/sim/modbus_server.hpp",
               "!instruments/include/hb/sim/hmr2300_pty.hpp",
               "!instruments/include/hb/sim/scpi_server.hpp",
               "!instruments/include/hb/sim/chamber_server.hpp")
        + _under("instruments/src/sim"),
        uses=_set("hb_instruments", "hb_common"),
        role="simulator"),
    "hb_sim_servers": Rule(
        files=("instruments/include/hb/sim/modbus_server.hpp",
               "instruments/include/hb/sim/hmr2300_pty.hpp",
               "instruments/include/hb/sim/scpi_server.hpp",
               "instruments/include/hb/sim/chamber_server.hpp")
        + _under("instruments/src/sim_servers"),
        uses=_set("hb_sim", "hb_instruments", "hb_common", "hb_modbus_protocol",
                  "hb_hmr2300_protocol", "hb_scpi_protocol"),
        role="simulator"),
    "hb_sequencer": Rule(
        files=_under("sequencer/include/hb/sequencer") + _under("sequencer/src"),
        uses=_set("hb_instruments", "hb_calib", "hb_common")),
    "hb_analysis": Rule(
        files=_under("analysis/include/hb/analysis") + _under("analysis/src"),
        uses=_set("hb_calib", "hb_db", "hb_common", "hb_instruments")),
    "hb_report": Rule(
        files=_under("report/include/hb/report") + _under("report/src")
        + _under("report/src/figures"),
        uses=_set("hb_analysis", "hb_calib", "hb_db", "hb_common", "hb_instruments")),
    "hb_app": Rule(
        files=_under("app/include/hb/app") + _under("app/src"),
        uses=_BELOW_APP),
    # The central store's support, a module the application loads (libhb_central.so): it
    # implements an interface of the application's and links only the storage below it.
    "hb_central": Rule(
        files=_under("app/central"),
        uses=_set("hb_app", "hb_db_pg", "hb_db", "hb_common"),
        links=_set("hb_db_pg", "hb_db", "hb_common")),
    "hb_server": Rule(
        files=_under("bench/server/include/hb/server") + _under("bench/server/src")
        + ("bench/web/*",),
        uses=_BELOW_APP | _set("hb_app"),
        links=_set("hb_app", "hb_report", "hb_analysis", "hb_common"),
        includes=_APP_INTERFACES,
        role="front end"),
    # hb_central: not linked, but built with the program that loads it.
    "bench": Rule(
        files=_under("bench/cli"),
        uses=_BELOW_APP | _set("hb_app", "hb_server", "hb_central"),
        links=_set("hb_app", "hb_report", "hb_common", "hb_server", "hb_central"),
        includes=_APP_INTERFACES + ("hb/server/*",),
        role="front end"),
}

# The folders of product source; every code file in them belongs to exactly one target.
PRODUCT_FOLDERS = ("common", "calib", "db", "instruments", "cage", "sequencer", "analysis",
                   "report", "app", "bench")
CODE_SUFFIXES = {".cpp", ".hpp", ".h", ".cc", ".c", ".js", ".html", ".css"}
INCLUDE_SCANNED = {".cpp", ".hpp", ".h", ".cc", ".c"}


def is_ours(target: str) -> bool:
    return target.startswith("hb_") or target == "bench"


# --------------------------------------------------------------------------------------------
# The build graph.

NODE = re.compile(r'^\s*"(node\d+)"\s*\[\s*label\s*=\s*"([^"]*)"')
EDGE = re.compile(r'^\s*"(node\d+)"\s*->\s*"(node\d+)"')
OBJECT = re.compile(r"CMakeFiles/([^/\s]+)\.dir/")


@dataclass
class Build:
    targets: set       # every target and library in the graph
    edges: dict        # target -> the targets it links directly
    compiled: dict     # source file (relative to the source folder) -> targets compiling it


def configure(source_dir: Path, cmake: str = "cmake") -> Build:
    with tempfile.TemporaryDirectory(prefix="hb-layering-") as tmp:
        dot = Path(tmp) / "deps.dot"
        run = subprocess.run([cmake, "-S", str(source_dir), "-B", tmp, "-G", "Ninja",
                              "-DHB_BUILD_TESTS=OFF", "-DHB_BUILD_BENCHMARKS=OFF",
                              # one compile command per source file, not per unity batch
                              "-DHB_UNITY_BUILD=OFF",
                              f"--graphviz={dot}"],
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        if run.returncode != 0:
            sys.stdout.write(run.stdout)
            raise SystemExit(f"layering: cmake could not configure {source_dir}")
        names, targets, edges = {}, set(), {}
        for line in dot.read_text().splitlines():
            if m := NODE.match(line):
                names[m.group(1)] = m.group(2)
                targets.add(m.group(2))
            elif m := EDGE.match(line):
                if m.group(1) in names and m.group(2) in names:
                    edges.setdefault(names[m.group(1)], set()).add(names[m.group(2)])
        compiled = {}
        root = source_dir.resolve()
        for entry in json.loads((Path(tmp) / "compile_commands.json").read_text()):
            file = Path(entry["directory"], entry["file"]).resolve()
            if not file.is_relative_to(root):
                continue  # generated (the version, the station page's files)
            command = entry.get("command") or " ".join(entry.get("arguments", []))
            m = OBJECT.search(entry.get("output", "") or command)
            if m:
                compiled.setdefault(file.relative_to(root).as_posix(), set()).add(m.group(1))
        return Build(targets, edges, compiled)


def reach(edges: dict, start: str) -> set:
    seen, todo = set(), [start]
    while todo:
        for d in edges.get(todo.pop(), ()):
            if d not in seen:
                seen.add(d)
                todo.append(d)
    return seen


def check_links(build: Build) -> list:
    failures = []
    ours = {t for t in build.targets if is_ours(t)}
    for target in sorted(ours - set(RULES)):
        failures.append(f"link: {target}: a target of ours without a rule (add it to RULES)")
    for target, rule in RULES.items():
        if target not in build.targets:
            failures.append(f"link: {target}: not in the build graph (renamed? update RULES)")
            continue
        for bad in sorted({t for t in reach(build.edges, target) if is_ours(t)} - rule.uses):
            failures.append(f"link: {target} -> {bad}: {target} must not use {bad}")
        if rule.links is not None:
            for bad in sorted({t for t in build.edges.get(target, ()) if is_ours(t)}
                              - rule.links):
                failures.append(f"link: {target} -> {bad}: {rule.role} {target} links only "
                                f"{', '.join(sorted(rule.links))}")
        if rule.role == "driver":
            for sim in sorted(t for t in reach(build.edges, target)
                              if RULES.get(t, Rule(files=())).role == "simulator"):
                failures.append(f"link: {target} -> {sim}: the driver {target} reaches the "
                                f"simulator {sim}")
    return failures


# --------------------------------------------------------------------------------------------
# The files and their includes.

INCLUDE = re.compile(r'^\s*#\s*include\s*([<"])([^">]+)[">]')


def expand(source_dir: Path, patterns) -> set:
    files = set()
    for pattern in patterns:
        if pattern.startswith("!"):
            files -= {p for p in files if fnmatch.fnmatchcase(p, pattern[1:])}
        else:
            files |= {p.relative_to(source_dir).as_posix()
                      for p in source_dir.glob(pattern) if p.is_file()}
    return files


def include_path(file: str):
    """The path a public header is included by: what follows its include/ folder."""
    parts = file.split("/")
    if "include" in parts[:-1]:
        return "/".join(parts[parts.index("include") + 1:])
    return None


@dataclass
class Tree:
    files: dict        # target -> its files
    owner: dict        # file -> its target
    header_owner: dict  # include path ("hb/db/store.hpp") -> its target


def read_tree(source_dir: Path) -> (Tree, list):
    failures, files, owner, header_owner = [], {}, {}, {}
    for target, rule in RULES.items():
        files[target] = expand(source_dir, rule.files)
        for f in sorted(files[target]):
            if f in owner:
                failures.append(f"file: {f}: claimed by both {owner[f]} and {target}")
                continue
            owner[f] = target
            if (inc := include_path(f)) is not None:
                header_owner[inc] = target
    for folder in PRODUCT_FOLDERS:
        for p in sorted((source_dir / folder).rglob("*")):
            rel = p.relative_to(source_dir).as_posix()
            if p.is_file() and p.suffix in CODE_SUFFIXES and rel not in owner:
                failures.append(f"file: {rel}: belongs to no target (add it to RULES)")
    return Tree(files, owner, header_owner), failures


def check_compiled(build: Build, tree: Tree) -> list:
    """The table's files are the files CMake compiles, target by target."""
    failures = []
    for file, targets in sorted(build.compiled.items()):
        for target in sorted(t for t in targets if is_ours(t)):
            if tree.owner.get(file) != target:
                failures.append(f"file: {file}: CMake compiles it into {target}, the rules give "
                                f"it to {tree.owner.get(file, 'no target')}")
    for target, files in tree.files.items():
        for file in sorted(f for f in files if f.endswith((".cpp", ".cc", ".c"))):
            if file not in build.compiled:
                failures.append(f"file: {file}: a source of {target} that CMake compiles into "
                                f"no target")
    return failures


def judge_include(source_dir: Path, tree: Tree, target: str, file: str, bracket: str,
                  inc: str):
    """What is wrong with one include of `file` (a file of `target`), or None."""
    rule = RULES[target]
    if inc.startswith("hb/"):
        owner = tree.header_owner.get(inc)
        if owner is None:
            return "a header no target owns"
        if owner == target:
            return None
        if owner not in rule.uses:
            return f"owned by {owner}, which {target} must not use"
        if rule.includes is not None and not any(fnmatch.fnmatchcase(inc, g)
                                                 for g in rule.includes):
            return f"owned by {owner}, not an interface the {rule.role} {target} may include"
        return None
    # A local include ("api.hpp", "figures/plot.hpp"): a file of the same target, found next
    # to the including file or among the target's files.
    here = ((source_dir / file).parent / inc).resolve()
    if here.is_file() and here.is_relative_to(source_dir):
        owner = tree.owner.get(here.relative_to(source_dir).as_posix())
        return None if owner == target else f"a file of {owner or 'no target'}, not of {target}"
    if any(f.endswith("/" + inc) for f in tree.files[target]):
        return None
    return f"no file of {target}"


def check_includes(source_dir: Path, tree: Tree) -> (list, int, int):
    failures, n_files, n_includes = [], 0, 0
    for target in RULES:
        for file in sorted(tree.files[target]):
            if Path(file).suffix not in INCLUDE_SCANNED:
                continue
            n_files += 1
            text = (source_dir / file).read_text(errors="replace")
            for number, line in enumerate(text.splitlines(), 1):
                m = INCLUDE.match(line)
                # <...> includes are third-party or the system's, unless they name hb/.
                if not m or (m.group(1) == "<" and not m.group(2).startswith("hb/")):
                    continue
                bracket, inc = m.groups()
                n_includes += 1
                if (why := judge_include(source_dir, tree, target, file, bracket, inc)):
                    closing = ">" if bracket == "<" else '"'
                    failures.append(f"include: {file}:{number}: #include {bracket}{inc}"
                                    f"{closing}: {why}")
    return failures, n_files, n_includes


# --------------------------------------------------------------------------------------------


def check(source_dir: Path, cmake: str) -> int:
    build = configure(source_dir, cmake)
    tree, failures = read_tree(source_dir)
    failures += check_links(build)
    failures += check_compiled(build, tree)
    include_failures, n_files, n_includes = check_includes(source_dir, tree)
    failures += include_failures
    ours = {t for t in build.targets if is_ours(t)}
    n_edges = sum(1 for t, ds in build.edges.items() if t in ours for d in ds if d in ours)
    for f in failures:
        print("layering:", f)
    print(f"layering: {len(ours)} targets of ours, {n_edges} link edges between them, "
          f"{n_files} files, {n_includes} includes checked, {len(failures)} violation(s)")
    return 1 if failures else 0


# --------------------------------------------------------------------------------------------
# --plant: the check fails when it should.

PLANTED_INCLUDES = {
    "bench/server/src/planted_violation.cpp": "hb/db/store.hpp",
    "analysis/src/planted_violation.cpp": "hb/sequencer/plan.hpp",
}
PLANTED_LINK = ("instruments/CMakeLists.txt", "target_link_libraries(hb_modbus PRIVATE hb_sim)")
EXPECTED_FROM_LINK = [re.compile(r"^layering: link: hb_modbus -> hb_sim: hb_modbus must not use"),
                      re.compile(r"^layering: link: hb_modbus -> hb_sim: the driver hb_modbus "
                                 r"reaches the simulator")]


def run_check(source_dir: Path, cmake: str) -> (int, list):
    run = subprocess.run([sys.executable, __file__, "--source-dir", str(source_dir),
                          "--cmake", cmake], stdout=subprocess.PIPE, text=True)
    lines = [l for l in run.stdout.splitlines() if not re.match(r"^layering: \d+ targets", l)]
    return run.returncode, lines


def copy_tree(source_dir: Path, into: Path) -> Path:
    copy = into / "src"

    def skip(folder, names):
        return [n for n in names if n == ".git"
                or (Path(folder, n) / "CMakeCache.txt").exists()]  # build folders
    shutil.copytree(source_dir, copy, ignore=skip, symlinks=True)
    return copy


def plant(source_dir: Path, cmake: str) -> int:
    problems = []
    with tempfile.TemporaryDirectory(prefix="hb-layering-plant-") as tmp:
        # The copy's own violations first: the planted ones are what planting adds to them.
        copy = copy_tree(source_dir, Path(tmp))
        _, baseline = run_check(copy, cmake)
        for file, header in PLANTED_INCLUDES.items():
            (copy / file).write_text(f'// A planted violation.\n#include "{header}"\n')
        rc, planted = run_check(copy, cmake)
        new = [l for l in planted if l not in baseline]
        lost = [l for l in baseline if l not in planted]
        expected = [f'layering: include: {f}:2: #include "{h}"' for f, h in
                    PLANTED_INCLUDES.items()]
        for e in expected:
            if not any(l.startswith(e + ":") for l in new):
                problems.append(f"the planted include was not reported: {e}")
        for l in new:
            if not any(l.startswith(e + ":") for e in expected):
                problems.append(f"reported besides the planted includes: {l}")
        for l in lost:
            problems.append(f"no longer reported with the planted includes: {l}")
        if rc != 1:
            problems.append(f"exit status {rc} with the planted includes, not 1")
        print(f"plant: includes: {len(new)} new violation(s):", *new, sep="\n  ")

        for file in PLANTED_INCLUDES:
            (copy / file).unlink()
        cmakelists = copy / PLANTED_LINK[0]
        cmakelists.write_text(cmakelists.read_text() + "\n" + PLANTED_LINK[1] + "\n")
        rc, planted = run_check(copy, cmake)
        new = [l for l in planted if l not in baseline]
        lost = [l for l in baseline if l not in planted]
        for e in EXPECTED_FROM_LINK:
            if not any(e.match(l) for l in new):
                problems.append(f"the planted link was not reported: {e.pattern}")
        for l in new:
            if not any(e.match(l) for e in EXPECTED_FROM_LINK):
                problems.append(f"reported besides the planted link: {l}")
        for l in lost:
            problems.append(f"no longer reported with the planted link: {l}")
        if rc != 1:
            problems.append(f"exit status {rc} with the planted link, not 1")
        print(f"plant: link: {len(new)} new violation(s):", *new, sep="\n  ")
    for p in problems:
        print("plant: FAILED:", p)
    print(f"plant: {len(baseline)} violation(s) on the unplanted copy; "
          f"{'the check found exactly what was planted' if not problems else 'FAILED'}")
    return 1 if problems else 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--source-dir", required=True, type=Path)
    parser.add_argument("--cmake", default="cmake")
    parser.add_argument("--plant", action="store_true",
                        help="check that planted violations are reported, and only those")
    args = parser.parse_args()
    source_dir = args.source_dir.resolve()
    return plant(source_dir, args.cmake) if args.plant else check(source_dir, args.cmake)


if __name__ == "__main__":
    sys.exit(main())
