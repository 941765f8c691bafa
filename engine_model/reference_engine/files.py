"""The reference engine's files: the model and its tables, by path relative to a project
folder (urdf/, torques/), written atomically or compared with what is there."""
from __future__ import annotations

import os
from pathlib import Path

from .build import build_urdf
from .spec import SOURCE, SPEEDS
from .tables import cam_table, coolant_table, crank_table, csv_text, fip_table, gas_table

MODEL = Path("urdf") / "timing_train_i6.urdf"


def urdf_text() -> str:
    """The model file: its spec, urdf/timing_train_i6.toml, checked and built."""
    return build_urdf(SOURCE)


def outputs() -> dict[Path, str]:
    """Relative path -> text of every file: the model and, per speed of ``SPEEDS``, the
    crank speed, FIP, coolant and exhaust gas tables, and the two cam lift tables."""
    files = {MODEL: urdf_text()}
    t = Path("torques")
    for kind, label in (("in", "intake"), ("ex", "exhaust")):
        files[t / f"cam_{label}.csv"] = csv_text("angle_deg,lift_m", *cam_table(kind))
    for rpm in SPEEDS:
        files[t / f"crank_speed_{rpm}.csv"] = csv_text("angle_deg,speed_rad_s", *crank_table(rpm))
        files[t / f"fip_{rpm}.csv"] = csv_text("angle_deg,torque_Nm", *fip_table(rpm))
        files[t / f"coolant_{rpm}.csv"] = csv_text("angle_deg,torque_Nm", *coolant_table(rpm))
        files[t / f"gas_exhaust_{rpm}.csv"] = csv_text("angle_deg,torque_Nm", *gas_table(rpm))
    return files


def write_outputs(root: Path, files: dict[Path, str] | None = None) -> list[Path]:
    """Write ``files`` (default: ``outputs()``) under the project folder ``root``, each
    through a temporary file renamed into place; returns the paths written."""
    written = []
    for rel, text in (outputs() if files is None else files).items():
        path = Path(root) / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(path.suffix + ".tmp")
        try:
            tmp.write_text(text)
            os.replace(tmp, path)
        finally:
            tmp.unlink(missing_ok=True)
        written.append(path)
    return written


def out_of_date(root: Path, files: dict[Path, str] | None = None) -> list[Path]:
    """The relative paths of ``files`` (default: ``outputs()``) that are missing under
    ``root`` or whose text differs."""
    stale = []
    for rel, text in (outputs() if files is None else files).items():
        path = Path(root) / rel
        if not path.is_file() or path.read_text() != text:
            stale.append(rel)
    return stale
