"""Reading a material file written by ``tidem calibrate``.

The format (YAML): ``contact`` (the law's name: linear, rolling), ``kn``
[N/m], ``ks`` [N/m] or ``ks_kn`` (ks / kn), ``mu`` (contact friction
coefficient), ``mu_r`` (rolling friction, optional), ``density`` [kg/m^3],
``damping`` (normal viscous damping ratio), ``source`` (what it was
calibrated on); other keys (fit quality, the bulk friction angle ``phi_deg``
...) are kept in the record.  :func:`read_material_file` is the one place
that knows this format.
"""

from __future__ import annotations

from pathlib import Path

from .schema import CaseError, load_yaml, show

__all__ = ["read_material_file"]

_REQUIRED = ("contact", "kn", "mu", "density")


def read_material_file(path, key: str = "material_file") -> tuple[dict, dict]:
    """``(material, record)``: the material as the case format's ``material:``
    keys (name, density, kn, ks, friction, rolling_friction, damping_ratio,
    contact), and the file's content with its path for summary.json.  Errors
    are one line naming ``key`` and the file's key."""
    p = Path(path)
    if not p.is_file():
        raise CaseError(key, f"no material file {str(path)!r}")
    data = load_yaml(p.read_text(encoding="utf-8"), source=str(p))
    if not isinstance(data, dict):
        raise CaseError(key, f"{p.name}: expected a mapping, got {show(data)}")
    for k in _REQUIRED:
        if k not in data:
            raise CaseError(f"{key}.{k}", f"{p.name}: missing (a material file has "
                                          f"{', '.join(_REQUIRED)}, ks or ks_kn)")
    if ("ks" in data) == ("ks_kn" in data):
        raise CaseError(f"{key}.ks", f"{p.name}: give ks or ks_kn, exactly one")
    for k in ("kn", "ks", "ks_kn", "mu", "mu_r", "density", "damping"):
        if k in data and not isinstance(data[k], (int, float)) or isinstance(data.get(k), bool):
            raise CaseError(f"{key}.{k}", f"{p.name}: expected a number, got {show(data[k])}")
    kn = float(data["kn"])
    ks = float(data["ks"]) if "ks" in data else float(data["ks_kn"]) * kn
    material = {"name": "fill", "density": float(data["density"]), "kn": kn, "ks": ks,
                "friction": float(data["mu"]), "damping_ratio": float(data.get("damping", 0.0)),
                "contact": str(data["contact"])}
    if data.get("mu_r") is not None:
        material["rolling_friction"] = float(data["mu_r"])
    record = {"path": str(p), **data}
    return material, record
