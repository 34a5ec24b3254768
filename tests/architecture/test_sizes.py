#!/usr/bin/python3
"""The product's parts stay a size a maintainer can hold: no top-level folder holds more than a
quarter of the product's source lines, and no product source file is longer than 700 lines.

Product source is the code the program is built from (C++ and the station page's files) in the
product's folders; tests, benchmarks, fuzzers, tools, docs, scripts and packaging are not.
"""

import argparse
import sys
from pathlib import Path

PRODUCT_FOLDERS = ["common", "calib", "db", "instruments", "cage", "sequencer", "analysis",
                   "report", "app", "bench"]
SOURCE_SUFFIXES = {".cpp", ".hpp", ".h", ".js", ".html", ".css"}
MAX_FOLDER_SHARE = 0.25
MAX_FILE_LINES = 700


def lines_of(path: Path) -> int:
    with open(path, "rb") as f:
        return sum(1 for _ in f)


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--source-dir", required=True)
    parser.add_argument("--max-folder-share", type=float, default=MAX_FOLDER_SHARE)
    parser.add_argument("--max-file-lines", type=int, default=MAX_FILE_LINES)
    args = parser.parse_args()
    root = Path(args.source_dir)
    per_folder, failures = {}, []
    for folder in PRODUCT_FOLDERS:
        total = 0
        for path in sorted((root / folder).rglob("*")):
            if not path.is_file() or path.suffix not in SOURCE_SUFFIXES:
                continue
            n = lines_of(path)
            total += n
            if n > args.max_file_lines:
                failures.append(f"{path.relative_to(root)}: {n} lines, more than "
                                f"{args.max_file_lines}")
        per_folder[folder] = total
    product = sum(per_folder.values())
    for folder, n in sorted(per_folder.items(), key=lambda kv: -kv[1]):
        share = n / product if product else 0.0
        print(f"sizes: {folder + '/':<13} {n:6d} lines  {100 * share:5.1f} %")
        if share > args.max_folder_share:
            failures.append(f"{folder}/: {100 * share:.1f} % of the product's {product} source "
                            f"lines, more than {100 * args.max_folder_share:.0f} %")
    for f in failures:
        print("sizes:", f)
    print(f"sizes: {product} product source lines in {len(per_folder)} folders, "
          f"{len(failures)} violation(s)")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
