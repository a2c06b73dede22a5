"""The benchmark tables of the docs, generated from the result files under benchmarks/results/.

    python benchmarks/tables.py            # rewrite every table between its markers in docs/
    python benchmarks/tables.py --check    # exit 1 if a page's table differs from what the files give

Each table is a folder, `benchmarks/results/<table>/`, and each of its rows one JSON file,
`<row>.json`, holding at least:

    table                 the folder's name
    row                   the file's name without .json
    values                {column: cell}, cells as markdown text; the columns are the keys, in order
    command               the documented command that produced the row
    commit                the commit the number came from
    machine               what it ran on
    date                  when (the commit's date)
    tuned_on_these_seeds  true, false or "unknown": were the row's seeds also used to tune the recipe?

and optionally `order` (rows sort by it, then by file name; a fraction puts a new row between two),
`commit_source` and `notes`. A page shows a table between two marker comments:

    <!-- table:learning_sac -->
    (generated)
    <!-- /table -->

The columns are the union of the rows' `values` keys; a row without a column leaves its cell empty.
A "tuned on these seeds" column is added where a row's seeds were tuned on, and a "commit" column
where the rows come from more than one commit.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
DOCS = ROOT / "docs"
REQUIRED = ("table", "row", "values", "command", "commit", "machine", "date", "tuned_on_these_seeds")
MARKER = re.compile(r"<!-- table:(?P<name>[\w.-]+) -->\n?(?P<body>.*?)<!-- /table -->", re.DOTALL)
TUNED = {True: "yes", False: "no", "unknown": "unknown"}


def load_tables(results: Path = RESULTS) -> dict[str, list[dict]]:
    """{table: its rows, in order}; a malformed file raises ValueError naming it."""
    tables = {}
    for folder in sorted(p for p in results.iterdir() if p.is_dir()):
        rows = []
        for path in sorted(folder.glob("*.json")):
            try:
                row = json.loads(path.read_text())
            except json.JSONDecodeError as err:
                raise ValueError(f"{path}: not JSON ({err})") from err
            missing = [k for k in REQUIRED if k not in row]
            if missing:
                raise ValueError(f"{path}: missing {', '.join(missing)}")
            if row["table"] != folder.name or row["row"] != path.stem:
                raise ValueError(f"{path}: table/row say {row['table']}/{row['row']}, not {folder.name}/{path.stem}")
            if row["tuned_on_these_seeds"] not in TUNED or not isinstance(row["values"], dict):
                raise ValueError(f"{path}: tuned_on_these_seeds must be true, false or \"unknown\"; values a mapping")
            rows.append((row.get("order", 0), path.name, row))
        if rows:
            tables[folder.name] = [row for *_, row in sorted(rows, key=lambda r: (r[0], r[1]))]
    return tables


def cell(value) -> str:
    return str(value).replace("|", "\\|").replace("\n", " ")


def render(name: str, rows: list[dict]) -> str:
    columns = list(dict.fromkeys(k for row in rows for k in row["values"]))
    tuned = any(row["tuned_on_these_seeds"] is True for row in rows)
    commits = list(dict.fromkeys(row["commit"] for row in rows))
    header = columns + (["tuned on these seeds"] if tuned else []) + (["commit"] if len(commits) > 1 else [])
    lines = ["| " + " | ".join(cell(c) for c in header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        cells = [row["values"].get(c, "") for c in columns]
        cells += [TUNED[row["tuned_on_these_seeds"]]] if tuned else []
        cells += [row["commit"]] if len(commits) > 1 else []
        lines.append("| " + " | ".join(cell(c) for c in cells) + " |")
    machines = "; ".join(dict.fromkeys(row["machine"] for row in rows))
    at = f"commit {commits[0]}" if len(commits) == 1 else "the commit of each row"
    lines += ["", f"*From `benchmarks/results/{name}/` ({len(rows)} rows, {at}): {machines}.*"]
    return "\n".join(lines) + "\n"


def fill(text: str, tables: dict[str, list[dict]], page: str, shown: set[str]) -> str:
    def table(match: re.Match) -> str:
        name = match["name"]
        if name not in tables:
            raise KeyError(f"{page}: <!-- table:{name} --> has no benchmarks/results/{name}/")
        shown.add(name)
        return f"<!-- table:{name} -->\n{render(name, tables[name])}<!-- /table -->"

    return MARKER.sub(table, text)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="change nothing; exit 1 if a table is out of date")
    args = parser.parse_args(argv)
    try:
        tables = load_tables()
        shown: set[str] = set()
        stale = []
        for page in sorted(DOCS.rglob("*.md")):
            text = page.read_text()
            new = fill(text, tables, str(page.relative_to(ROOT)), shown)
            if new != text:
                stale.append(page.relative_to(ROOT))
                if not args.check:
                    page.write_text(new)
    except (ValueError, KeyError) as err:
        print(f"tables: {err.args[0]}", file=sys.stderr)
        return 1
    unshown = sorted(set(tables) - shown)
    for name in unshown:
        print(f"tables: benchmarks/results/{name}/ is shown on no page "
              f"(add <!-- table:{name} --> and <!-- /table --> to one)", file=sys.stderr)
    if args.check:
        for page in stale:
            print(f"tables: {page} is out of date: run python benchmarks/tables.py", file=sys.stderr)
        return 1 if stale or unshown else 0
    for page in stale:
        print(f"rewrote {page}")
    return 1 if unshown else 0


if __name__ == "__main__":
    sys.exit(main())
