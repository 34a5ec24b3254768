#!/usr/bin/python3
"""docs/architecture.md names every part: every product source folder and every target of ours.

A product source folder is any folder under the product folders (common, calib, db,
instruments, sequencer, analysis, report, app, bench) that holds a .cpp, .hpp, .h, .js, .html
or .css file itself; the page must name it by its full path from the top of the tree
("instruments/src/sim_servers" or "instruments/src/sim_servers/"; a longer path does not name
the folders above it). A target of ours is a library or executable of CMake's target graph
whose name starts with hb_, and the program `bench`; the page must name it as a whole word
(hb_modbus_protocol does not name hb_modbus).

--doc checks another copy of the page (to see this test fail: remove a line).
"""

import argparse
import re
import sys
from pathlib import Path

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_layering import PRODUCT_FOLDERS, configure, is_ours  # noqa: E402

SUFFIXES = {".cpp", ".hpp", ".h", ".js", ".html", ".css"}
PATH_CHAR = r"[\w./-]"


def source_folders(source_dir: Path) -> list:
    folders = set()
    for top in PRODUCT_FOLDERS:
        for p in (source_dir / top).rglob("*"):
            if p.is_file() and p.suffix in SUFFIXES:
                folders.add(p.parent.relative_to(source_dir).as_posix())
    return sorted(folders)


def names_folder(doc: str, folder: str) -> bool:
    return re.search(rf"(?<!{PATH_CHAR}){re.escape(folder)}/?(?!{PATH_CHAR})", doc) is not None


def names_target(doc: str, target: str) -> bool:
    return re.search(rf"(?<!\w){re.escape(target)}(?!\w)", doc) is not None


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--source-dir", required=True, type=Path)
    parser.add_argument("--doc", type=Path, help="default: docs/architecture.md of the source")
    parser.add_argument("--cmake", default="cmake")
    args = parser.parse_args()
    source_dir = args.source_dir.resolve()
    doc_path = args.doc or source_dir / "docs" / "architecture.md"
    doc = doc_path.read_text()

    folders = source_folders(source_dir)
    targets = sorted(t for t in configure(source_dir, args.cmake).targets if is_ours(t))
    missing = [f"the folder {f}/" for f in folders if not names_folder(doc, f)]
    missing += [f"the target {t}" for t in targets if not names_target(doc, t)]
    for m in missing:
        print(f"docs: {doc_path.name} does not name {m}")
    print(f"docs: {len(folders)} product source folders, {len(targets)} targets of ours, "
          f"{len(missing)} not named in {doc_path}")
    return 1 if missing else 0


if __name__ == "__main__":
    sys.exit(main())
