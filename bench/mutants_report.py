#!/usr/bin/env python3
"""The table of docs/testing.md from cargo-mutants' outcomes: one row per module.

    python3 bench/mutants_report.py mutants.out/outcomes.json [more outcomes.json ...]

Counts every mutant once (a later file's outcome for the same mutant replaces an earlier one, so
a rerun of the survivors after new tests updates their row). The `explained` column counts the
survivors that docs/testing.md names exactly (its table of survivors), read from docs/testing.md itself.
"""
import collections
import json
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def main():
    outcome = {}
    for path in sys.argv[1:]:
        with open(path) as f:
            for o in json.load(f)["outcomes"]:
                mutant = o["scenario"].get("Mutant") if isinstance(o["scenario"], dict) else None
                if mutant:
                    outcome[mutant["name"]] = (mutant["file"], o["summary"])
    # A survivor is explained when docs/testing.md names it exactly (in its table of survivors).
    explained_text = ""
    mutants_md = os.path.join(ROOT, "docs/testing.md")
    if os.path.exists(mutants_md):
        with open(mutants_md) as f:
            explained_text = f.read()
    def named(name):  # in a table cell a `|` is written `\|`
        return any(f"`{n}`" in explained_text for n in (name, name.replace("|", "\\|")))

    explained = collections.Counter(file for name, (file, s) in outcome.items() if s == "MissedMutant" and named(name))
    rows = collections.defaultdict(collections.Counter)
    for file, summary in outcome.values():
        rows[file][summary] += 1
    print("| module | mutants | caught | missed | unviable | timeout | explained |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for file in sorted(rows):
        c = rows[file]
        print(f"| `{file}` | {sum(c.values())} | {c['CaughtMutant']} | {c['MissedMutant']} | {c['Unviable']} | {c['Timeout']} | {explained[file]} |")
    unexplained = sorted(name for name, (_, s) in outcome.items() if s == "MissedMutant" and not named(name))
    if unexplained:
        print("\nnot explained in docs/testing.md:")
        for name in unexplained:
            print(f"- `{name}`")


if __name__ == "__main__":
    main()
