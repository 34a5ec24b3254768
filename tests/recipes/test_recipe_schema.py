#!/usr/bin/env python3
"""The recipe JSON Schema against a third-party validator and against the real loader.

Parts (one ctest test each, see CMakeLists.txt beside this file):
  schema    the schema is a valid draft 2020-12 schema, and every property it declares
            has a title and a description (editors show them)
  shipped   every recipe in recipes/ is valid under the schema and passes `bench check`
  accepted  hand-written recipes that use every key and step kind: valid under the schema
            and accepted by `bench check` (the schema is not stricter than the loader)
  broken    structurally broken recipes: refused by the schema and by `bench check`
            (exit status 2), so the two agree
  semantic  recipes whose structure is fine but whose meaning is not (limits, rates,
            identifiability): the schema accepts them, `bench check` refuses them. These
            rules stay with the loader by design.

Usage: test_recipe_schema.py --source-dir DIR --bench PATH [--part NAME ...]
"""
import argparse
import copy
import json
import os
import subprocess
import sys
import tempfile

try:
    import jsonschema
    from jsonschema import Draft202012Validator
except ImportError:
    print("RecipeSchema: FAILED: the Python module jsonschema (with draft 2020-12) is missing: "
          "install Debian's package python3-jsonschema")
    sys.exit(1)


def base_recipe():
    """A small valid recipe that every broken case starts from."""
    return {
        "recipe": "schema-test",
        "format_version": 1,
        "description": "base of the schema tests",
        "sensor": {"model": "HMR2300R", "rate_hz": 10, "format": "ascii"},
        "defaults": {"settle_s": 1.0, "samples": 20, "field_tolerance_nT": 5.0},
        "limits": {"max_field_nT": 10000},
        "steps": [
            {"zero_field": {"sessions": 2, "power_cycle": True, "off_s": 0.5, "on_s": 1.0,
                            "duration_s": 3}},
            {"axis_sweep": {"axes": ["x", "y", "z"], "levels_nT": [2000, 5000]}},
            {"validate": {"vectors_nT": [[1000, 2000, 3000]], "limit_per_axis_nT": 50}},
        ],
        "analysis": {"model": "paper", "compare": ["paper-no-b"], "estimator": "paper"},
    }


def apply(change):
    """base_recipe() changed by `change`: in place, or replaced by what a replace_with()
    change returns."""
    r = base_recipe()
    result = change(r)
    return result if getattr(change, "replaces", False) else r


def replace_with(doc):
    """A change that replaces the whole document."""
    def change(_):
        return copy.deepcopy(doc)
    change.replaces = True
    return change


def all_of(*changes):
    """Several changes, in order."""
    def change(r):
        for c in changes:
            c(r)
    return change


def every_key_recipe():
    """Every key and step kind the loader knows, with valid values."""
    return {
        "recipe": "every-key",
        "format_version": 1,
        "description": "",
        # A check: its settle times of 0 would bias a calibration's fit, which bench check
        # refuses for a recipe that issues certificates, and only warns of for a check.
        "purpose": "check",
        "sensor": {"model": "HMR2300", "rate_hz": 20, "format": "binary"},
        "defaults": {"settle_s": 0, "samples": 10, "field_tolerance_nT": 2.5},
        "limits": {"max_field_nT": 6000},
        "steps": [
            {"prompt": {"message": "Close the door of the coil room"}},
            {"power_cycle": {}},
            {"power_cycle": {"off_s": 0, "on_s": 3}},
            {"zero_field": {"sessions": 1}},
            {"zero_field": {"sessions": 2, "power_cycle": False, "samples": 5, "settle_s": 3,
                            "field_tolerance_nT": 8}},
            {"zero_field": {"sessions": 1, "power_cycle": True, "duration_s": 1.5}},
            {"axis_sweep": {"axes": ["z", "x"],
                            "levels_nT": {"from": 1000, "to": 3000, "step": 1000},
                            "order": "up-down", "settle_s": 1, "samples": 7,
                            "field_tolerance_nT": 6}},
            {"axis_sweep": {"axes": ["y"], "levels_nT": [4000, 1000], "polarity": "both",
                            "order": "ascending"}},
            {"axis_sweep": {"axes": ["x"], "levels_nT": [-500, 500], "polarity": "positive"}},
            {"field": {"field_nT": [1500, -2500, 800]}},
            {"field": {"field_nT": [0, 0, 0], "role": "check", "settle_s": 0.5, "samples": 3,
                       "field_tolerance_nT": 10}},
            {"field": {"field_nT": [100.5, 0, 0], "role": "fit"}},
            {"wait": {"seconds": 0.5}},
            {"validate": {"vectors_nT": [[1000, 2000, 3000], [-1000, 0, 5]],
                          "limit_per_axis_nT": 40, "settle_s": 2, "samples": 4,
                          "field_tolerance_nT": 5}},
        ],
        "analysis": {"model": "affine", "compare": []},
    }


def set_in(path, value):
    """A change that sets recipe[path...] = value."""
    def change(r):
        node = r
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = copy.deepcopy(value)
    return change


def delete_in(path):
    """A change that deletes recipe[path...]."""
    def change(r):
        node = r
        for key in path[:-1]:
            node = node[key]
        del node[path[-1]]
    return change


def append_step(step):
    """A change that adds a step at the end."""
    return lambda r: r["steps"].append(copy.deepcopy(step))


ACCEPTED = {
    "every key and step kind": every_key_recipe(),
    "no optional objects": {
        "recipe": "minimal",
        "format_version": 1,
        "sensor": {"model": "HMR2300R", "rate_hz": 10, "format": "ascii"},
        "steps": [
            {"zero_field": {"sessions": 1}},
            {"axis_sweep": {"axes": ["x", "y", "z"], "levels_nT": [1000, 2000]}},
        ],
    },
    "format_version written 1.0, samples written 20.0": apply(all_of(
        set_in(["format_version"], 1.0), set_in(["defaults", "samples"], 20.0))),
    "analysis without compare": apply(set_in(["analysis"], {"model": "paper"})),
    "a $schema key naming the schema for editors": apply(set_in(["$schema"], "./recipe.schema.json")),
    "purpose check": apply(set_in(["purpose"], "check")),
    "empty analysis object": apply(set_in(["analysis"], {})),
}

SWEEP = ["steps", 1, "axis_sweep"]
ZERO = ["steps", 0, "zero_field"]
VALIDATE = ["steps", 2, "validate"]

BROKEN = {
    # unknown keys
    "unknown key at the top level": set_in(["stpes"], []),
    "unknown key in sensor": set_in(["sensor", "baud"], 9600),
    "a purpose that is neither calibration nor check": set_in(["purpose"], "demo"),
    "unknown key in defaults": set_in(["defaults", "settle"], 1),
    "unknown key in limits": set_in(["limits", "max_current_A"], 1),
    "unknown key in analysis": set_in(["analysis", "models"], ["paper"]),
    "unknown key inside a step": set_in(SWEEP + ["levls_nT"], [1, 2]),
    "unknown key in a level range": set_in(SWEEP + ["levels_nT"],
                                           {"from": 500, "to": 5000, "by": 500}),
    "unknown key in a wait": append_step({"wait": {"seconds": 1, "minutes": 1}}),
    "unknown key in a power cycle": append_step({"power_cycle": {"off_s": 1, "delay_s": 1}}),
    # the shape of a step
    "a step with two kind keys": append_step({"wait": {"seconds": 1},
                                              "prompt": {"message": "x"}}),
    "a step with no kind key": append_step({}),
    "an unknown step kind": append_step({"dance": {}}),
    "a step that is not an object": append_step(["wait", 1]),
    "a step body that is not an object": set_in(["steps", 1], {"axis_sweep": []}),
    # wrong types
    "recipe name a number": set_in(["recipe"], 7),
    "description not a string": set_in(["description"], ["a", "b"]),
    "rate_hz a string": set_in(["sensor", "rate_hz"], "10"),
    "settle_s a string": set_in(["defaults", "settle_s"], "2"),
    "samples a fraction": set_in(["defaults", "samples"], 2.5),
    "sessions a fraction": set_in(ZERO + ["sessions"], 1.5),
    "power_cycle a string": set_in(ZERO + ["power_cycle"], "yes"),
    "power_cycle a number": set_in(ZERO + ["power_cycle"], 1),
    "steps an object": set_in(["steps"], {"wait": {"seconds": 1}}),
    "axes a string": set_in(SWEEP + ["axes"], "xyz"),
    "a level a string": set_in(SWEEP + ["levels_nT"], [2000, "5000"]),
    "levels a number": set_in(SWEEP + ["levels_nT"], 2000),
    "a field vector of two numbers": append_step({"field": {"field_nT": [1, 2]}}),
    "a field vector of four numbers": append_step({"field": {"field_nT": [1, 2, 3, 4]}}),
    "a validation vector holding a string": set_in(VALIDATE + ["vectors_nT"],
                                                   [[1000, "2000", 3000]]),
    "a prompt message a number": append_step({"prompt": {"message": 3}}),
    "compare a string": set_in(["analysis", "compare"], "affine"),
    "an unknown estimator": set_in(["analysis", "estimator"], "session"),
    "sensor an array": set_in(["sensor"], ["HMR2300R", 10, "ascii"]),
    "limits a number": set_in(["limits"], 10000),
    "a null value": set_in(["defaults", "field_tolerance_nT"], None),
    # missing required keys
    "no recipe name": delete_in(["recipe"]),
    "no format_version": delete_in(["format_version"]),
    "no sensor": delete_in(["sensor"]),
    "no steps": delete_in(["steps"]),
    "no sensor model": delete_in(["sensor", "model"]),
    "no sensor rate": delete_in(["sensor", "rate_hz"]),
    "no sensor format": delete_in(["sensor", "format"]),
    "limits without max_field_nT": set_in(["limits"], {}),
    "zero_field without sessions": set_in(["steps", 0], {"zero_field": {"power_cycle": True}}),
    "axis_sweep without levels": delete_in(SWEEP + ["levels_nT"]),
    "axis_sweep without axes": delete_in(SWEEP + ["axes"]),
    "a level range without step": set_in(SWEEP + ["levels_nT"], {"from": 500, "to": 5000}),
    "validate without a limit": delete_in(VALIDATE + ["limit_per_axis_nT"]),
    "validate without vectors": delete_in(VALIDATE + ["vectors_nT"]),
    "field without field_nT": append_step({"field": {"role": "check"}}),
    "prompt without message": append_step({"prompt": {}}),
    "wait without seconds": append_step({"wait": {}}),
    # counts and bounds
    "zero sessions": set_in(ZERO + ["sessions"], 0),
    "negative sessions": set_in(ZERO + ["sessions"], -3),
    "more than 10000 sessions": set_in(ZERO + ["sessions"], 10001),
    "zero samples": set_in(["defaults", "samples"], 0),
    "negative samples in a step": set_in(SWEEP + ["samples"], -1),
    "negative settle": set_in(["defaults", "settle_s"], -1),
    "zero field tolerance": set_in(["defaults", "field_tolerance_nT"], 0),
    "zero rate": set_in(["sensor", "rate_hz"], 0),
    "zero max field": set_in(["limits", "max_field_nT"], 0),
    "zero duration": set_in(ZERO + ["duration_s"], 0),
    "negative off_s": set_in(ZERO + ["off_s"], -0.5),
    "zero level step": set_in(SWEEP + ["levels_nT"], {"from": 500, "to": 5000, "step": 0}),
    "zero validation limit": set_in(VALIDATE + ["limit_per_axis_nT"], 0),
    "zero wait": append_step({"wait": {"seconds": 0}}),
    "empty steps": set_in(["steps"], []),
    "empty axes": set_in(SWEEP + ["axes"], []),
    "empty level list": set_in(SWEEP + ["levels_nT"], []),
    "empty validation vectors": set_in(VALIDATE + ["vectors_nT"], []),
    "empty recipe name": set_in(["recipe"], ""),
    "empty prompt message": append_step({"prompt": {"message": ""}}),
    "a repeated axis": set_in(SWEEP + ["axes"], ["x", "y", "x"]),
    "a repeated level": set_in(SWEEP + ["levels_nT"], [2000, 5000, 2000]),
    "a repeated compared model": set_in(["analysis", "compare"], ["affine", "affine"]),
    # bad enumeration values
    "format_version 2": set_in(["format_version"], 2),
    "format_version a string": set_in(["format_version"], "1"),
    "unknown sensor model": set_in(["sensor", "model"], "HMC5883"),
    "unknown sensor format": set_in(["sensor", "format"], "hex"),
    "unknown axis": set_in(SWEEP + ["axes"], ["x", "w"]),
    "unknown polarity": set_in(SWEEP + ["polarity"], "negative"),
    "unknown order": set_in(SWEEP + ["order"], "random"),
    "unknown field role": append_step({"field": {"field_nT": [0, 0, 0], "role": "validation"}}),
    "unknown analysis model": set_in(["analysis", "model"], "afine"),
    "unknown compared model": set_in(["analysis", "compare"], ["paper-b"]),
    # not a recipe at all
    "a document that is an array": replace_with([base_recipe()]),
    "a document that is a string": replace_with("hmr2300-paper"),
}

# Fine structure, wrong meaning: the loader's job, not the schema's.
SEMANTIC = {
    "a rate the sensor does not offer": set_in(["sensor", "rate_hz"], 15),
    "an ASCII rate beyond the serial link": set_in(["sensor", "rate_hz"], 100),
    "a level beyond limits.max_field_nT": set_in(SWEEP + ["levels_nT"], [2000, 20000]),
    "a validation vector beyond the limit": set_in(VALIDATE + ["vectors_nT"],
                                                   [[1000, 12000, 0]]),
    "a level range that runs backwards": set_in(SWEEP + ["levels_nT"],
                                                {"from": 5000, "to": 500, "step": 500}),
    "polarity both with a negative level": all_of(set_in(SWEEP + ["levels_nT"], [-2000, 5000]),
                                                  set_in(SWEEP + ["polarity"], "both")),
    "duration_s together with samples": set_in(ZERO + ["samples"], 30),
    "a duration shorter than one sample": set_in(ZERO + ["duration_s"], 0.01),
    "off_s without power_cycle": set_in(ZERO + ["power_cycle"], False),
    "the primary model compared again": set_in(["analysis", "compare"], ["paper"]),
    "model paper without a zero_field step": lambda r: r["steps"].pop(0),
    "model paper with one level on an axis": set_in(SWEEP + ["levels_nT"], [2000]),
    "model affine on a rank-2 design": all_of(set_in(["analysis"], {"model": "affine"}),
                                              set_in(SWEEP + ["axes"], ["x", "y"]),
                                              set_in(SWEEP + ["levels_nT"], [2000])),
}


class Checker:
    def __init__(self, source_dir, bench):
        self.source_dir = source_dir
        self.bench = bench
        schema_path = os.path.join(source_dir, "recipes", "recipe.schema.json")
        with open(schema_path, encoding="utf-8") as f:
            self.schema = json.load(f)
        self.validator = Draft202012Validator(self.schema)
        self.tmp = tempfile.TemporaryDirectory(prefix="recipe-schema-")
        self.passed = 0
        self.failed = []

    def ok(self, name):
        self.passed += 1
        print(f"ok    {name}")

    def fail(self, name, why):
        self.failed.append(name)
        print(f"FAIL  {name}: {why}")

    def schema_errors(self, doc):
        return sorted(self.validator.iter_errors(doc), key=lambda e: [str(p) for p in e.path])

    def bench_check(self, path):
        """(exit status, stderr) of `bench check PATH`."""
        if not os.access(self.bench, os.X_OK):
            raise SystemExit(f"RecipeSchema: FAILED: no bench program at {self.bench} "
                             "(build the bench target first)")
        run = subprocess.run([self.bench, "check", path], capture_output=True, text=True,
                             timeout=60)
        return run.returncode, run.stderr.strip().replace(path, "RECIPE")

    def write(self, name, doc):
        path = os.path.join(self.tmp.name, f"case-{self.passed + len(self.failed)}.json")
        with open(path, "w", encoding="utf-8") as f:
            json.dump(doc, f, indent=1)
        return path

    # --- parts ---

    def part_schema(self):
        try:
            Draft202012Validator.check_schema(self.schema)
            self.ok("the schema is a valid draft 2020-12 schema")
        except jsonschema.exceptions.SchemaError as e:
            self.fail("the schema is a valid draft 2020-12 schema", e.message)
        if self.schema.get("$schema") == "https://json-schema.org/draft/2020-12/schema":
            self.ok("the schema declares draft 2020-12")
        else:
            self.fail("the schema declares draft 2020-12", repr(self.schema.get("$schema")))

        missing = []

        def resolve(node):
            ref = node.get("$ref", "")
            if ref.startswith("#/$defs/"):
                return self.schema["$defs"][ref[len("#/$defs/"):]]
            return {}

        def walk(node, where):
            if isinstance(node, dict):
                for key, sub in node.get("properties", {}).items():
                    target = resolve(sub)
                    for word in ("title", "description"):
                        if word not in sub and word not in target:
                            missing.append(f"{where}.{key} has no {word}")
                for key, sub in node.items():
                    walk(sub, f"{where}/{key}")
            elif isinstance(node, list):
                for i, sub in enumerate(node):
                    walk(sub, f"{where}[{i}]")

        walk(self.schema, "#")
        name = "every property has a title and a description"
        if missing:
            self.fail(name, "; ".join(missing))
        else:
            self.ok(name)

    def part_shipped(self):
        folder = os.path.join(self.source_dir, "recipes")
        recipes = sorted(f for f in os.listdir(folder)
                         if f.endswith(".json") and not f.endswith(".schema.json"))
        if not recipes:
            self.fail("shipped recipes", f"no recipe found in {folder}")
        for file in recipes:
            path = os.path.join(folder, file)
            with open(path, encoding="utf-8") as f:
                doc = json.load(f)
            # A coil-system recipe names its own schema; a DUT recipe is checked under the
            # recipe schema whatever it names.
            if doc.get("$schema") == "./coil-system.schema.json":
                with open(os.path.join(folder, "coil-system.schema.json"), encoding="utf-8") as f:
                    errors = sorted(Draft202012Validator(json.load(f)).iter_errors(doc),
                                    key=lambda e: [str(p) for p in e.path])
            else:
                errors = self.schema_errors(doc)
            if errors:
                self.fail(f"{file} is valid under the schema",
                          "; ".join(f"{list(e.path)}: {e.message}" for e in errors))
            else:
                self.ok(f"{file} is valid under the schema")
            status, err = self.bench_check(path)
            if status == 0:
                self.ok(f"{file} passes bench check")
            else:
                self.fail(f"{file} passes bench check", f"exit {status}: {err}")

    def part_accepted(self):
        for name, doc in ACCEPTED.items():
            errors = self.schema_errors(doc)
            status, err = self.bench_check(self.write(name, doc))
            if errors:
                self.fail(f"{name}: valid under the schema",
                          "; ".join(f"{list(e.path)}: {e.message}" for e in errors))
            elif status != 0:
                self.fail(f"{name}: accepted by bench check", f"exit {status}: {err}")
            else:
                self.ok(f"{name}: valid under the schema and accepted by bench check")

    def part_broken(self):
        for name, change in BROKEN.items():
            doc = apply(change)
            errors = self.schema_errors(doc)
            status, err = self.bench_check(self.write(name, doc))
            if not errors:
                self.fail(name, "the schema accepts it")
            elif status != 2:
                self.fail(name, f"the schema refuses it but bench check exits {status}"
                                f" (expected 2): {err}")
            else:
                self.ok(f"{name}: refused by both ({err})")

    def part_semantic(self):
        for name, change in SEMANTIC.items():
            doc = apply(change)
            errors = self.schema_errors(doc)
            status, err = self.bench_check(self.write(name, doc))
            if errors:
                self.fail(name, "the schema refuses it (this rule belongs to the loader): " +
                          "; ".join(e.message for e in errors))
            elif status != 2:
                self.fail(name, f"bench check exits {status}, expected 2")
            else:
                self.ok(f"{name}: schema accepts, bench check refuses ({err})")


def main():
    parts = ["schema", "shipped", "accepted", "broken", "semantic"]
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--source-dir", required=True, help="the project's source folder")
    ap.add_argument("--bench", required=True, help="the bench program")
    ap.add_argument("--part", action="append", choices=parts,
                    help="what to check (repeatable; default all)")
    args = ap.parse_args()
    checker = Checker(args.source_dir, args.bench)
    for part in args.part or parts:
        getattr(checker, f"part_{part}")()
    failed = len(checker.failed)
    print(f"{checker.passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
