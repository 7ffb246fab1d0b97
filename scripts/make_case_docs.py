"""Regenerate docs/case_format.md from the case schemas (python scripts/make_case_docs.py)."""
from pathlib import Path

from tidem.io import CASE_SCHEMA, LAB_CASE_SCHEMA, schema_docs
from tidem.io.stability_schema import DYKE_CASE_SCHEMA, SLOPE_CASE_SCHEMA

HEADER = """# Case file format

A case is a YAML file; `tidem validate CASE.yaml` checks it and `tidem run CASE.yaml --out DIR`
runs it. Every key below has the default shown unless marked `required`. Keys of a list item
are written `list[].key`; keys that exist only for one `type:` are written `key[type=name].sub`.
Any value can be replaced from the command line with `--set key.path=value`
(e.g. `--set materials[0].friction=0.3`), and the `smoke:` section holds overrides, in the same
dotted form, that `--smoke` applies for a small, quick run.

There are four kinds of case: a simulation case (`walls`, `particles`, `run`: below), a
lab test case (a `test:` section: [further down](#lab-test-cases)), a slope case (a `slope:`
section: [slope cases](#slope-cases)) and a shaken dyke (a `shaking:` section:
[dyke cases](#dyke-cases)).

The built-in cases in `tidem/data/cases/` are complete examples.

This file is generated from the schema by `scripts/make_case_docs.py`; do not edit it by hand.

## Simulation cases

"""

LAB_HEADER = """
## Lab test cases

A case with a `test:` section runs a lab test instead: `specimen` says how the sample is made
(its cell, size, size distribution, porosity or particle count, densification), `test` which test
runs and its parameters, `output` what is recorded. The materials are those above. A list of
confining pressures (`test.sigma3: [100e3, 200e3]`) runs one test per pressure on the same
sample and plots the curves together. Outputs, the phases of each test and the equations of its
measures: [docs/lab/](lab/README.md).

"""

SLOPE_HEADER = """
## Slope cases

A case with a `slope:` section builds a fill, carves the slope, removes the retaining line and
judges it with the criteria of seed 004 §3.2-3.3: [docs/slope.md](slope.md). The material is
`material:` (the keys of a material above, one material) or `material_file:` (written by
`tidem calibrate`).

"""

DYKE_HEADER = """
## Dyke cases

A case with a `shaking:` section builds a dyke (`dyke:`) the same way and shakes it from its
base row: [docs/seismic.md](seismic.md).

"""


def main() -> None:
    target = Path(__file__).resolve().parent.parent / "docs" / "case_format.md"
    target.write_text(HEADER + schema_docs(CASE_SCHEMA) + LAB_HEADER + schema_docs(LAB_CASE_SCHEMA)
                      + SLOPE_HEADER + schema_docs(SLOPE_CASE_SCHEMA)
                      + DYKE_HEADER + schema_docs(DYKE_CASE_SCHEMA),
                      encoding="utf-8")
    print(f"wrote {target.name}")


if __name__ == "__main__":
    main()
