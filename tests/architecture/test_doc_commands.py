#!/usr/bin/python3
"""The commands the documentation shows print what it shows, and end as it says.

Pages: README.md and every .md under docs/. A command block is a fenced block
(```text, ```sh, ```console, ```shell or one with no language) with a command of `bench`
in it, written one of two ways:

  console style   `$ bench check recipes/quick.json`, the lines below it up to the next
                  `$ ` being everything it prints (stdout and stderr as one stream);
  shell style     `bench correct ...` with no `$`, the `# ` comment lines right below it
                  being what it prints; with no such lines the page shows no output, and
                  only the exit status is checked.

A line `(exit status N)` among the output says the status; without one it must be 0. A line
holding only `…` stands for any number of lines the page leaves out.

Every command block is run, unless NOT_RUN below names it with the reason: each in a fresh
temporary folder holding a copy of the source's recipes/, every command of the block in
order (other shell commands too: a block's `printf ... > row1.csv` is part of the example),
with `bench` on PATH being the program under test. Files a page asks the reader to write
from a JSON block of the page are written first (FILES_FROM_THE_PAGE). What legitimately
differs between two runs is replaced, in the page and in the output alike, by the named
patterns of VARYING; nothing is skipped.

Pages also list refusals without the command that prints them, in ```text blocks of
`bench: ...` lines only: each such line is printed, whole, with exit status 2, by one input
of MESSAGES, or MESSAGES_NOT_RUN says why it is not.

The index, docs/README.md, must link to every page of docs/.

--plant changes one shown line of the first block that is run and expects that line to be
reported, so the check is seen to fail.
"""

import argparse
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

# Blocks not run, by page and the start of one of the block's commands: why not.
NOT_RUN = {
    ("README.md", "./scripts/bench sim"):
        "starts `bench sim`, a server that runs until killed, on a fixed port",
    ("docs/api.md", "bench serve"):
        "starts the station server, which does not end, and talks to it with curl",
    ("docs/station.md", "bench serve"):
        "starts the station server, which does not end; one line names a real controller",
    ("docs/fleet.md", "bench sync --config bench.json --db /var/lib/bench/bench.db"):
        "needs a lab's PostgreSQL server and its 118 runs",
    ("docs/fleet.md", "bench sync [--to"): "a synopsis: placeholders, not a command",
    ("docs/cage.md", "bench calibrate-coils [--config"): "a synopsis: placeholders, not a command",
    ("docs/cage.md", "bench trace NUMBER"): "a synopsis: placeholders, not a command",
    ("docs/fleet.md", "bench report --serial HMR-0042 --db postgresql://"):
        "needs a lab's PostgreSQL server",
    ("docs/recipes.md", "bench check RECIPE"): "a synopsis: placeholders, not a command",
    ("docs/quality.md", "bench chart --serial SN"): "a synopsis: placeholders, not a command",
    ("docs/quality.md", "bench interval --serial SN"): "a synopsis: placeholders, not a command",
    ("docs/quality.md", "bench compare --serial SN"): "a synopsis, and it needs PostgreSQL",
    ("docs/recipes.md", "jsonschema -i recipes/quick.json"):
        "runs `jsonschema`, a tool the test machine need not have; the same "
        "`bench check recipes/quick.json` is checked with its output at the top of the page",
    ("docs/reports.md", "bench export RUN"): "a synopsis: placeholders, not a command",
    ("docs/simulation.md", "bench sim [--coil-listen"): "a synopsis: placeholders, not a command",
    ("docs/simulation.md", "bench sim --coil-listen 127.0.0.1:1502"):
        "starts `bench sim`, a server that runs until killed, on a fixed port",
    ("docs/storage.md", "bench resume RUN"): "a synopsis: placeholders, not a command",
    ("docs/protocols/coil-controller-modbus.md", "build/bin/bench sim"):
        "starts `bench sim`, a server that runs until killed, on a fixed port",
    ("docs/protocols/chamber-modbus.md", "build/bin/bench sim"):
        "starts `bench sim`, a server that runs until killed, on a fixed port",
    ("docs/protocols/hmr2300.md", "build/bin/bench sim"):
        "starts `bench sim`, a server that runs until killed, and talks to it with socat",
}

# Files a page tells the reader to write from one of its ```json blocks: (page, file name)
# -> the first key of that block's object and its value, which tells the block apart.
FILES_FROM_THE_PAGE = {
    ("docs/calibration.md", "paper-eq11.json"): '"model": "paper"',
    ("docs/recipes.md", "demo-all-kinds.json"): '"recipe": "demo-all-kinds"',
    ("docs/simulation.md", "dut-4711.json"): '"serial": "DUT-4711"',
    ("docs/cage.md", "sim-cage.json"): '"coil": "sim-supplies"',
    ("docs/cage.md", "certified-cage.json"): '"due": "2099-06-30"',
}

# Pages also list messages without the command that prints them: ```text blocks of
# `bench: ...` lines only. Every such line is printed by one case here, (page, the start of
# the line) -> (files to write, the command), and must be the whole of what it prints, with
# exit status 2; or MESSAGES_NOT_RUN says why not.
CHECK = "bench check recipes/quick.json --config bench.json"
RUN = "bench run recipes/quick.json --config bench.json --db x.db"
REAL = '"coil": "modbus-tcp://h?unit=1", "magnetometer": '
RECIPE_OF_TWO_LEVELS_OF_3_SAMPLES = """{ "recipe": "r", "format_version": 1,
  "sensor": { "model": "HMR2300R", "rate_hz": 10, "format": "ascii" },
  "steps": [ { "zero_field": { "sessions": 2, "samples": 30 } },
             { "axis_sweep": { "axes": ["x", "y", "z"], "levels_nT": [1000, 2000], "samples": 3 } } ],
  "analysis": { "model": "paper", "compare": [] } }
"""


def config(text):
    return {"bench.json": text}


MESSAGES = {
    ("docs/configuration.md", "bench: bench.json: (document): malformed JSON"):
        (config('{ "coil": "sim",\n'), CHECK),
    ("docs/configuration.md", "bench: bench.json: (document): must be an object"):
        (config("[]"), CHECK),
    ("docs/configuration.md", "bench: bench.json: (document): unknown key"):
        (config('{ "coil": "sim", "powr": "none" }'), CHECK),
    ("docs/configuration.md", "bench: bench.json: station: unknown key"):
        (config('{ "station": { "idd": "CAGE2" } }'), CHECK),
    ("docs/configuration.md", "bench: bench.json: coil: must be a string"):
        (config('{ "coil": 5 }'), CHECK),
    ("docs/configuration.md", "bench: bench.json: power: must be"):
        (config('{ "power": "relay" }'), CHECK),
    ("docs/configuration.md", "bench: bench.json: sim: must be an object"):
        (config('{ "sim": 1 }'), CHECK),
    ("docs/configuration.md", "bench: bench.json: sim.seed: must be an integer 0 or more"):
        (config('{ "sim": { "seed": -1 } }'), CHECK),
    ("docs/configuration.md", "bench: bench.json: sim.seed: must be an integer 0.."):
        (config('{ "sim": { "seed": 18446744073709551616 } }'), CHECK),
    ("docs/configuration.md", "bench: bench.json: sim.sensor.B0_nT[1]:"):
        (config('{ "sim": { "sensor": { "B0_nT": [0, 1e300, 0] } } }'), CHECK),
    ("docs/configuration.md", "bench: bench.json: sim.sensor.A[0][0]:"):
        (config('{ "sim": { "sensor": { "A": [[7, 0, 0], [0, 1, 0], [0, 0, 1]] } } }'), CHECK),
    ("docs/configuration.md", "bench: bench.json: sim.coil.tau_s: must be at most"):
        (config('{ "sim": { "coil": { "tau_s": 1e300 } } }'), CHECK),
    ("docs/configuration.md", "bench: bench.json: sim.sensor.serial:"):
        (config('{ "sim": { "sensor": { "serial": "" } } }'), CHECK),
    ("docs/configuration.md", "bench: bench.json: sim.sensor.A:"):
        (config('{ "sim": { "sensor": { "A": [[1, 0, 0], [0, 1, 0]] } } }'), CHECK),
    ("docs/configuration.md", "bench: bench.json: sim.sensor: give b_ij_nT or b_nT"):
        (config('{ "sim": { "sensor": { "b_nT": [0, 0, 0], '
                '"b_ij_nT": [[0, 0, 0], [0, 0, 0], [0, 0, 0]] } } }'), CHECK),
    ("docs/configuration.md", "bench: bench.json: sim.sensor.noise_nT:"):
        (config('{ "sim": { "sensor": { "noise_nT": -1 } } }'), CHECK),
    ("docs/configuration.md", "bench: bench.json: sim.sensor.quantize:"):
        (config('{ "sim": { "sensor": { "quantize": 1 } } }'), CHECK),
    ("docs/configuration.md", "bench: bench.json: sim.coil.tau_s: must be > 0"):
        (config('{ "sim": { "coil": { "tau_s": 0 } } }'), CHECK),
    ("docs/configuration.md", "bench: bench.json: sim.coil: unknown key"):
        (config('{ "sim": { "coil": { "field_limit_nT": 9000 } } }'), CHECK),
    ("docs/configuration.md", "bench: bench.json: sim.faults[0]: missing key"):
        (config('{ "sim": { "faults": [ { "fault": "late_reply", "at_request": 9 } ] } }'),
         CHECK),
    ("docs/configuration.md", "bench: bench.json: sim.faults[0].fault: unknown fault"):
        (config('{ "sim": { "faults": [ { "fault": "sensor_jam", "at_s": 1 } ] } }'), CHECK),
    ("docs/configuration.md", "bench: bench.json: sim.faults[0]: give exactly one trigger"):
        (config('{ "sim": { "faults": [ { "fault": "sensor_stuck" } ] } }'), CHECK),
    ("docs/configuration.md", "bench: nope.json:"):
        ({}, "bench check recipes/quick.json --config nope.json"),
    ("docs/configuration.md", "bench: bench.json: coil: modbus URI"):
        (config('{ "coil": "modbus-tcp://h?unit=300", "magnetometer": "hmr2300:///dev/ttyUSB0" }'),
         RUN),
    ("docs/configuration.md", "bench: bench.json: magnetometer: hmr2300 URI"):
        (config("{ " + REAL + '"hmr2300:///dev/ttyUSB0?baud=4800" }'), RUN),
    ("docs/configuration.md", "bench: power: 'sim' is the in-process simulated relay"):
        (config("{ " + REAL + '"hmr2300:///dev/ttyUSB0", "power": "sim" }'), RUN),
    ("docs/configuration.md", "bench: an in-process simulated instrument"):
        (config("{ " + REAL + '"sim" }'), RUN),
    ("docs/simulation.md", "bench: an in-process simulated instrument"):
        (config("{ " + REAL + '"sim" }'), RUN),
    ("docs/recipes.md", "bench: r.json: analysis.model: model 'paper': the line of axis x"):
        ({"r.json": RECIPE_OF_TWO_LEVELS_OF_3_SAMPLES}, "bench check r.json"),
    ("docs/protocols/coil-controller-modbus.md", "bench: bench.json: coil: modbus URI 'modbus-tcp:"):
        (config('{ "coil": "modbus-tcp://h?unit=300", "magnetometer": "hmr2300:///dev/ttyUSB0" }'),
         RUN),
    ("docs/protocols/coil-controller-modbus.md", "bench: bench.json: coil: modbus URI 'modbus-udp:"):
        (config('{ "coil": "modbus-udp://h", "magnetometer": "hmr2300:///dev/ttyUSB0" }'), RUN),
    ("docs/protocols/coil-controller-modbus.md", "bench: bench.json: coil: modbus URI 'modbus-rtu:"):
        (config('{ "coil": "modbus-rtu://ttyS0", "magnetometer": "hmr2300:///dev/ttyUSB0" }'), RUN),
    ("docs/protocols/hmr2300.md", "bench: bench.json: magnetometer: hmr2300 URI 'hmr2300:///dev/ttyUSB0?baud"):
        (config("{ " + REAL + '"hmr2300:///dev/ttyUSB0?baud=4800" }'), RUN),
    ("docs/protocols/hmr2300.md", "bench: bench.json: magnetometer: hmr2300 URI 'hmr2300:///dev/ttyUSB0?id"):
        (config("{ " + REAL + '"hmr2300:///dev/ttyUSB0?id=99" }'), RUN),
    ("docs/protocols/hmr2300.md", "bench: bench.json: magnetometer: hmr2300 URI 'hmr2300:///dev/ttyUSB0?rate"):
        (config("{ " + REAL + '"hmr2300:///dev/ttyUSB0?rate=10" }'), RUN),
    ("docs/protocols/hmr2300.md", "bench: bench.json: magnetometer: hmr2300 URI 'hmr2300://dev"):
        (config("{ " + REAL + '"hmr2300://dev/ttyUSB0" }'), RUN),
}
MESSAGES_NOT_RUN = {
    ("docs/recipes.md", "bench: FILE: JSON.PATH: REASON"): "the form of every message, not one",
    ("docs/storage.md", "bench: run 1 (SIM-0001) was interrupted"):
        "needs a run whose process was killed mid-run (tests/e2e kills and resumes runs)",
    ("docs/fleet.md", "bench: run 12: sync to postgresql://"): "needs a PostgreSQL server",
    ("docs/fleet.md", "bench: run 2 ("): "needs a PostgreSQL server holding another run",
    ("docs/fleet.md", "bench: 1 run not synced"): "needs a PostgreSQL server holding another run",
    ("docs/fleet.md", "bench: run 1 (5b0e"): "needs a PostgreSQL server holding another run",
    ("docs/storage.md", "bench: run 1 stopped: the disk holding"):
        "needs a disk that fills up mid-run (tests/e2e/test_disk_full.cpp mounts one)",
    ("docs/storage.md", "bench: bench.db: cannot write beside it"):
        "needs a full disk (tests/e2e/test_disk_full.cpp mounts one)",
    ("docs/quality.md", "bench: check standard CHK-1 is out of control"):
        "needs 21 runs of a check standard (tests/e2e/test_check_standards.cpp makes them)",
}

# Paths of the pages that name places outside the folder a command runs in, and what they
# become there (the output's temporary folder is written back as /tmp by TEMP_FOLDER).
INSTALLED_RECIPES = "/usr/share/helmholtz-bench/recipes/"  # the .deb's recipes: the source's
TMP = "/tmp/"  # the reader's scratch folder: the command's own temporary folder

# What differs between two runs of the same command, in the order applied.
VARYING = [
    ("UUID", re.compile(r"\b[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}\b"),
     "<uuid>"),
    ("REPORT_FILE_DATE_AND_UUID8", re.compile(r"_\d{8}_[0-9a-f]{8}(?![0-9a-f])"), "_<date>_<uuid8>"),
    ("TIMESTAMP", re.compile(r"\b\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d(\.\d+)?Z"), "<timestamp>"),
    ("LISTING_MINUTE", re.compile(r"\b\d{4}-\d\d-\d\d \d\d:\d\d\b"), "<yyyy-mm-dd hh:mm>"),
    ("DATE", re.compile(r"\b\d{4}-\d\d-\d\d\b"), "<yyyy-mm-dd>"),
    # a bench that names no station is numbered by the id its database generated
    ("GENERATED_STATION_ID", re.compile(r"\bbench-[0-9a-f]{12}\b"), "bench-<station>"),
    ("CERTIFICATE_YEAR_AND_BOOK", re.compile(r"-(20\d\d)(-[0-9A-F]{6})?-(\d{6})\b"),
     r"-<year>-\3"),
    ("PROCESS_ID", re.compile(r"\bpid \d+\b"), "pid <pid>"),
]
ELLIPSIS = "…"
COMMAND_TIMEOUT_S = 60
EXIT_STATUS = re.compile(r"^\(exit status (\d+)\)$")
BENCH_COMMAND = re.compile(r"^(\./scripts/|build/bin/)?bench\s")
LANGUAGES = {"", "text", "sh", "console", "shell"}


@dataclass
class Command:
    line: int  # of the page, where the command starts
    text: str  # continuation lines joined
    shown: list = field(default_factory=list)  # (page line, text) of the output shown
    shows_output: bool = False  # console style always; shell style when `# ` lines follow


@dataclass
class Block:
    page: str
    line: int
    commands: list


def fenced_blocks(text: str):
    lines = text.split("\n")
    i = 0
    while i < len(lines):
        m = re.match(r"^(\s*)```(\S*)\s*$", lines[i])
        if not m:
            i += 1
            continue
        indent, lang, start = len(m.group(1)), m.group(2), i + 1
        body = []
        i += 1
        while i < len(lines) and not re.match(r"^\s*```\s*$", lines[i]):
            body.append((i + 1, lines[i][indent:] if lines[i][:indent].isspace() else lines[i]))
            i += 1
        i += 1
        yield start, lang, body


def join_continuations(body, k):
    first, text = body[k][0], body[k][1]
    while text.endswith("\\") and k + 1 < len(body):
        k += 1
        text = text[:-1] + " " + body[k][1].strip()
    return first, text, k


def parse_block(page: str, start: int, body) -> Block:
    console = any(t.startswith("$ ") for _, t in body)
    commands = []
    previous = None  # what the line above was: "command", "output" or None
    k = 0
    while k < len(body):
        n, t = body[k]
        if console and t.startswith("$ "):
            line, text, used = join_continuations([(n, t[2:])] + body[k + 1:], 0)
            commands.append(Command(line, text, shows_output=True))
            k += used
        elif console:
            if commands:
                commands[-1].shown.append((n, t))
        elif t.startswith("#"):
            # a comment right under a command (or under its output) is what it prints
            if previous in ("command", "output"):
                commands[-1].shown.append((n, t[2:] if t.startswith("# ") else t[1:]))
                commands[-1].shows_output = True
                previous = "output"
            else:
                previous = None
        elif t.strip():
            line, text, k = join_continuations(body, k)
            commands.append(Command(line, text))
            previous = "command"
        else:
            previous = None
        k += 1
    return Block(page, start, commands)


def pages(source_dir: Path):
    return [source_dir / "README.md"] + sorted((source_dir / "docs").rglob("*.md"))


def command_blocks(source_dir: Path):
    for p in pages(source_dir):
        page = p.relative_to(source_dir).as_posix()
        text = p.read_text()
        for start, lang, body in fenced_blocks(text):
            if lang not in LANGUAGES:
                continue
            block = parse_block(page, start, body)
            if any(BENCH_COMMAND.match(c.text) for c in block.commands):
                yield block, text


def json_blocks(text: str):
    for _, lang, body in fenced_blocks(text):
        if lang == "json":
            yield "\n".join(t for _, t in body) + "\n"


def normalise(line: str) -> str:
    for _, pattern, replacement in VARYING:
        line = pattern.sub(replacement, line)
    return line.rstrip()


def compare(shown, printed):
    """The first difference as (page line, shown text, printed text), or None. Lines are
    compared normalised; the difference is told as written, to be pasted into the page."""
    raw = [x.rstrip() for x in printed]
    while raw and not raw[-1]:
        raw.pop()
    got = [normalise(x) for x in raw]
    i = 0
    for s, (n, text) in enumerate(shown):
        want = normalise(text)
        if want == ELLIPSIS:
            rest = [(m, t) for m, t in shown[s + 1:] if normalise(t) != ELLIPSIS]
            if not rest:
                return None
            # the next shown line, at its first place at or after i
            while i < len(got) and got[i] != normalise(rest[0][1]):
                i += 1
            if i == len(got):
                return (rest[0][0], rest[0][1], "(not printed)")
            continue
        if i >= len(got):
            return (n, text, "(nothing more printed)")
        if got[i] != want:
            return (n, text, raw[i])
        i += 1
    if i < len(got):
        return (shown[-1][0] if shown else None, "(nothing more shown)", raw[i])
    return None


def run_block(block: Block, page_text: str, bench: Path, source_dir: Path, plant: bool):
    failures = []
    with tempfile.TemporaryDirectory(prefix="hb-doc-") as tmp:
        work = Path(tmp) / "work"
        tools = Path(tmp) / "tools"
        scratch = Path(tmp) / "tmp"
        for d in (work, tools, scratch):
            d.mkdir()
        shutil.copytree(source_dir / "recipes", work / "recipes")
        (tools / "bench").symlink_to(bench)
        for (page, name), marker in FILES_FROM_THE_PAGE.items():
            if page == block.page and any(name in c.text for c in block.commands):
                doc = next((j for j in json_blocks(page_text) if marker in j), None)
                if doc is None:
                    failures.append(f"{page}:{block.line}: no ```json block of the page "
                                    f"holds {marker}, to write as {name}")
                    return failures
                (work / name).write_text(doc)
        env = {k: v for k, v in os.environ.items()
               if k not in ("BENCH_DB", "BENCH_CONFIG", "COLUMNS")}
        env.update(PATH=f"{tools}:{os.environ.get('PATH', '/usr/bin:/bin')}", TZ="UTC",
                   HOME=str(scratch), TMPDIR=str(scratch))
        for c in block.commands:
            text = c.text.replace(INSTALLED_RECIPES, "recipes/").replace(TMP, f"{scratch}/")
            text = re.sub(r"^(\./scripts/|build/bin/)bench\s", "bench ", text)
            # its own process group, so a server a page starts in the background ends with it
            proc = subprocess.Popen(["bash", "-c", text], cwd=work, env=env,
                                    stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                    start_new_session=True)
            try:
                out, _ = proc.communicate(timeout=COMMAND_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.communicate()
                failures.append(f"{block.page}:{c.line}: `{c.text}` did not end within "
                                f"{COMMAND_TIMEOUT_S} s (a server? then list it in NOT_RUN)")
                return failures
            r = subprocess.CompletedProcess(proc.args, proc.returncode, out)
            printed = r.stdout.decode("utf-8", "replace").replace(f"{scratch}/", TMP) \
                .replace(str(work) + "/", "").split("\n")
            shown = [(n, t) for n, t in c.shown if not EXIT_STATUS.match(t.strip())]
            status = [int(EXIT_STATUS.match(t.strip()).group(1)) for _, t in c.shown
                      if EXIT_STATUS.match(t.strip())]
            want_status = status[0] if status else 0
            if plant and shown:
                shown[0] = (shown[0][0], shown[0][1] + " (planted)")
                plant = False
            where = f"{block.page}:{c.line}: `{c.text}`"
            if r.returncode != want_status:
                failures.append(f"{where}: exit status {r.returncode}, the page says "
                                f"{want_status}; it printed:\n    " + "\n    ".join(printed))
            if c.shows_output:
                d = compare(shown, printed)
                if d:
                    n, want, got = d
                    failures.append(f"{where}: line {n} of {block.page} differs\n"
                                    f"    page:  {want}\n    bench: {got}")
    return failures


def message_lines(page: str, text: str):
    """(page line, message) of the ```text blocks that hold only `bench: ` lines."""
    for _, lang, body in fenced_blocks(text):
        lines = [(n, t.strip()) for n, t in body if t.strip()]
        if lang == "text" and lines and all(t.startswith("bench: ") for _, t in lines):
            yield from lines


def run_messages(source_dir: Path, bench: Path):
    failures, checked, not_run, used = [], 0, [], set()
    for p in pages(source_dir):
        page = p.relative_to(source_dir).as_posix()
        for n, message in message_lines(page, p.read_text()):
            where = f"{page}:{n}"
            skip = [k for k in MESSAGES_NOT_RUN if k[0] == page and message.startswith(k[1])]
            if skip:
                used.add(skip[0])
                not_run.append(f"{where}: not run: `{message[:60]}…`: {MESSAGES_NOT_RUN[skip[0]]}")
                continue
            cases = [k for k in MESSAGES if k[0] == page and message.startswith(k[1])]
            if len(cases) != 1:
                failures.append(f"{where}: {len(cases)} cases of MESSAGES print `{message}`; "
                                "give it one, or say in MESSAGES_NOT_RUN why not")
                continue
            used.add(cases[0])
            files, command = MESSAGES[cases[0]]
            status, printed = run_in_fresh_folder(source_dir, bench, files, command)
            checked += 1
            got = [x.rstrip() for x in printed if x.strip()]
            if status != 2 or [normalise(x) for x in got] != [normalise(message)]:
                said = "" if status == 2 else f", exit status {status} (the page says 2)"
                failures.append(f"{where}: `{command}` with {files or 'no files'}{said}\n"
                                f"    page:  {message}\n    bench: "
                                + "\n           ".join(got or ["(nothing)"]))
    for key in sorted((set(MESSAGES) | set(MESSAGES_NOT_RUN)) - used):
        failures.append(f"{key[0]}: no message of the page starts with `{key[1]}`: "
                        "remove it from MESSAGES (or MESSAGES_NOT_RUN)")
    return failures, checked, not_run


def run_in_fresh_folder(source_dir: Path, bench: Path, files: dict, command: str):
    with tempfile.TemporaryDirectory(prefix="hb-doc-") as tmp:
        work, tools = Path(tmp) / "work", Path(tmp) / "tools"
        work.mkdir()
        tools.mkdir()
        shutil.copytree(source_dir / "recipes", work / "recipes")
        (tools / "bench").symlink_to(bench)
        for name, text in files.items():
            (work / name).write_text(text)
        env = {k: v for k, v in os.environ.items()
               if k not in ("BENCH_DB", "BENCH_CONFIG", "COLUMNS")}
        env.update(PATH=f"{tools}:{os.environ.get('PATH', '/usr/bin:/bin')}", TZ="UTC")
        r = subprocess.run(["bash", "-c", command], cwd=work, env=env, stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, timeout=COMMAND_TIMEOUT_S)
        return r.returncode, r.stdout.decode("utf-8", "replace").split("\n")


def index_misses(source_dir: Path):
    """The pages docs/README.md, the index of the documentation, does not link to."""
    index = (source_dir / "docs" / "README.md").read_text()
    linked = set(re.findall(r"\]\(([^)#\s]+\.md)(?:#[^)]*)?\)", index))
    pages = sorted(p.relative_to(source_dir / "docs").as_posix()
                   for p in (source_dir / "docs").rglob("*.md") if p.name != "README.md")
    return [f"docs/README.md: the index does not link to docs/{p}" for p in pages
            if p not in linked]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--source-dir", required=True, type=Path)
    parser.add_argument("--bench", required=True, type=Path)
    parser.add_argument("--plant", action="store_true")
    args = parser.parse_args()
    source_dir, bench = args.source_dir.resolve(), args.bench.resolve()

    failures, ran, not_run, listed = [], 0, [], set()
    plant = args.plant
    first_run = None
    for block, text in command_blocks(source_dir):
        key = next((k for k in NOT_RUN if k[0] == block.page
                    and any(c.text.startswith(k[1]) for c in block.commands)), None)
        first = next(c.text for c in block.commands if BENCH_COMMAND.match(c.text))
        if key:
            listed.add(key)
            not_run.append(f"{block.page}:{block.line}: not run: `{first}`: {NOT_RUN[key]}")
            continue
        f = run_block(block, text, bench, source_dir, plant)
        if plant and first_run is None:
            first_run = block
            plant = False
        failures += f
        ran += 1
    for key in sorted(set(NOT_RUN) - listed):
        failures.append(f"{key[0]}: NOT_RUN names `{key[1]}`, a command the page no longer "
                        "shows: remove it from the list")
    failures += index_misses(source_dir)
    message_failures, messages, messages_not_run = run_messages(source_dir, bench)
    failures += message_failures
    not_run += messages_not_run
    for line in not_run:
        print(line)
    for line in failures:
        print("FAIL " + line)
    print(f"doc commands: {ran} blocks run, {messages} messages printed, {len(not_run)} "
          f"not run, {len(failures)} failures")
    if args.plant:
        planted = [f for f in failures if "(planted)" in f]
        ok = first_run is not None and len(planted) == 1 and planted[0].startswith(
            f"{first_run.page}:")
        print("plant: " + ("reported" if ok else "NOT reported"))
        return 0 if ok else 1
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
