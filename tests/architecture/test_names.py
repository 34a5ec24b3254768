#!/usr/bin/python3
"""One convention for test files: a C++ file under tests/ that defines tests (TEST, TEST_F,
TEST_P) is named test_<what>.cpp, and a file named so defines tests. Helpers shared by several
test files are headers, or named for what they hold.

--plant checks that the check can fail: a copy of the tree with one test file renamed to
<what>_test.cpp and one helper renamed to test_<what>.cpp must give exactly those two.
"""

import argparse
import re
import shutil
import sys
import tempfile
from pathlib import Path

DEFINES_TESTS = re.compile(r"^\s*TEST(_F|_P)?\s*\(", re.MULTILINE)


def violations(root: Path) -> list[str]:
    out = []
    for path in sorted((root / "tests").rglob("*.cpp")):
        text = path.read_text(encoding="utf-8", errors="replace")
        named = path.name.startswith("test_")
        defines = bool(DEFINES_TESTS.search(text))
        rel = path.relative_to(root)
        if defines and not named:
            out.append(f"{rel}: defines tests but is not named test_*.cpp")
        elif named and not defines:
            out.append(f"{rel}: is named test_*.cpp but defines no test")
    return out


def plant(root: Path) -> int:
    with tempfile.TemporaryDirectory() as tmp:
        copy = Path(tmp) / "tree"
        shutil.copytree(root / "tests", copy / "tests")
        test_file = next(p for p in sorted((copy / "tests").rglob("test_*.cpp"))
                         if DEFINES_TESTS.search(p.read_text(encoding="utf-8")))
        moved = test_file.with_name(test_file.name[len("test_"):-len(".cpp")] + "_test.cpp")
        test_file.rename(moved)
        helper = copy / "tests" / "planted_helper.cpp"
        helper.write_text("int planted() { return 0; }\n", encoding="utf-8")
        named_helper = helper.with_name("test_planted_helper.cpp")
        helper.rename(named_helper)
        found = violations(copy)
        expected = {str(moved.relative_to(copy)), str(named_helper.relative_to(copy))}
        got = {v.split(":")[0] for v in found}
        print("names (planted):", *found, sep="\n  ")
        return 0 if got == expected else 1


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--source-dir", required=True)
    parser.add_argument("--plant", action="store_true")
    args = parser.parse_args()
    root = Path(args.source_dir)
    if args.plant:
        return plant(root)
    found = violations(root)
    for v in found:
        print("names:", v)
    print(f"names: {len(found)} violation(s)")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
