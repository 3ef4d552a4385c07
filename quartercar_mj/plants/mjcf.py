"""Finding, parsing and compiling the MJCF models; the elements every plant must name.

The models ship as package data (``quartercar_mj.mjcf``, the ``mjcf/`` folder of the
checkout), so a wheel install finds them as well as a checkout does.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import mujoco

from ..errors import InputError

MJCF_DIR = Path(str(resources.files("quartercar_mj.mjcf")))

# Elements the loop addresses by name; a user-supplied MJCF must provide them.
REQUIRED = {
    "joint": ("chassis_z", "hub_z"),
    "tendon": ("suspension",),
    "actuator": ("actuator",),
    "sensor": ("z_s", "zd_s", "chassis_acc", "z_u", "zd_u", "force"),
}


def load_spec(path: str | Path) -> mujoco.MjSpec:
    """Parse an MJCF file into an :class:`mujoco.MjSpec`.

    Raises
    ------
    InputError
        Missing file, or MuJoCo's parser rejects it (its first message line is kept).
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"MJCF file {str(p)!r} does not exist")
    if p.suffix.lower() != ".xml":
        raise InputError(f"MJCF file {str(p)!r} must be an .xml file")
    try:
        return mujoco.MjSpec.from_file(str(p))
    except Exception as exc:  # MuJoCo raises ValueError with a multi-line parser message
        first = " ".join(line.strip() for line in str(exc).splitlines() if line.strip()) or type(exc).__name__
        raise InputError(f"MJCF file {str(p)!r} is malformed: {first}") from None


def check_required(spec: mujoco.MjSpec, path: str) -> None:
    """Refuse a spec that lacks an element of :data:`REQUIRED` (naming its kind and name)."""
    finders = {"joint": spec.joint, "tendon": spec.tendon, "actuator": spec.actuator, "sensor": spec.sensor}
    for kind, names in REQUIRED.items():
        for name in names:
            if finders[kind](name) is None:
                raise InputError(f"MJCF file {path!r} lacks the {kind} named {name!r}")


def compile_spec(spec: mujoco.MjSpec, path: str | Path) -> mujoco.MjModel:
    """Compile an edited spec; MuJoCo's compiler errors become an :class:`InputError`."""
    try:
        return spec.compile()
    except Exception as exc:
        raise InputError(f"MJCF file {str(path)!r} does not compile: {str(exc).strip().splitlines()[0]}") from None


def has_sensor(m: mujoco.MjModel, name: str) -> bool:
    """Whether the compiled model has a sensor of this name."""
    return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, name) >= 0
