"""Regenerate docs/case_format.md from the case schema (python scripts/make_case_docs.py)."""
from pathlib import Path

from tidem.io import CASE_SCHEMA, schema_docs

HEADER = """# Case file format

A case is a YAML file; `tidem validate CASE.yaml` checks it and `tidem run CASE.yaml --out DIR`
runs it. Every key below has the default shown unless marked `required`. Keys of a list item
are written `list[].key`; keys that exist only for one `type:` are written `key[type=name].sub`.
Any value can be replaced from the command line with `--set key.path=value`
(e.g. `--set materials[0].friction=0.3`), and the `smoke:` section holds overrides, in the same
dotted form, that `--smoke` applies for a small, quick run.

The built-in cases in `tidem/data/cases/` are complete examples.

This file is generated from the schema by `scripts/make_case_docs.py`; do not edit it by hand.

"""


def main() -> None:
    target = Path(__file__).resolve().parent.parent / "docs" / "case_format.md"
    target.write_text(HEADER + schema_docs(CASE_SCHEMA), encoding="utf-8")
    print(f"wrote {target.name}")


if __name__ == "__main__":
    main()
