"""Finding, parsing and compiling the MJCF models; the elements every plant must name.

The models ship as package data (``quartercar_mj.mjcf``, the ``quartercar_mj/mjcf/`` folder of the
checkout), so a wheel install finds them as well as a checkout does.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from importlib import resources
from pathlib import Path

import mujoco

from ..errors import InputError
from ..inputs import MAX_MJCF_BYTES, check_input_file

MJCF_DIR = Path(str(resources.files("quartercar_mj.mjcf")))

# Elements the loop addresses by name; a user-supplied MJCF must provide them.
REQUIRED = {
    "joint": ("chassis_z", "hub_z"),
    "tendon": ("suspension",),
    "actuator": ("actuator",),
    "sensor": ("z_s", "zd_s", "chassis_acc", "z_u", "zd_u", "force"),
    "body": ("chassis", "hub"),
}


def load_spec(path: str | Path) -> mujoco.MjSpec:
    """Parse an MJCF file into an :class:`mujoco.MjSpec`.

    Raises
    ------
    InputError
        Missing file, or MuJoCo's parser rejects it (its first message line is kept).
    """
    p = check_input_file(path, "MJCF file", MAX_MJCF_BYTES)
    if p.suffix.lower() != ".xml":
        raise InputError(f"MJCF file {str(p)!r} must be an .xml file")
    check_referenced_files(p)
    try:
        return mujoco.MjSpec.from_file(str(p))
    except Exception as exc:  # MuJoCo raises ValueError with a multi-line parser message
        first = " ".join(line.strip() for line in str(exc).splitlines() if line.strip()) or type(exc).__name__
        raise InputError(f"MJCF file {str(p)!r} is malformed: {first}") from None


# Attributes naming a file MuJoCo reads, by element (``<include>``, and the assets).
_FILE_ATTRIBUTES = {
    "include": ("file",),
    "mesh": ("file",),
    "hfield": ("file",),
    "skin": ("file",),
    "model": ("file",),
    "texture": ("file", "fileright", "fileleft", "fileup", "filedown", "filefront", "fileback"),
}
# The compiler's folder for each asset kind (``<compiler meshdir= texturedir=>``; ``assetdir`` for all).
_ASSET_DIR = {"mesh": "meshdir", "hfield": "meshdir", "skin": "meshdir", "texture": "texturedir"}
# Included files followed at most this deep (MuJoCo refuses a recursive include itself).
MAX_INCLUDE_DEPTH = 32


def check_referenced_files(path: Path) -> None:
    """Check every file an MJCF file makes MuJoCo open as the top file is checked
    (:func:`~quartercar_mj.inputs.check_input_file`: a regular file, at most
    :data:`~quartercar_mj.inputs.MAX_MJCF_BYTES`), before MuJoCo opens any of them.

    MuJoCo's parser opens an ``<include>``'d file, a mesh, height field, skin, texture or
    attached model with a blocking read of the whole file: a FIFO there would hang the
    command and a huge file fill its memory. Included files are read (as the top file is)
    and their references followed. A name is looked up beside the file naming it and
    beside the top file (MuJoCo 3 resolves an include from either), an asset's also in
    the compiler's ``assetdir``/``meshdir``/``texturedir``; every candidate that exists is
    checked, and one found nowhere is left to MuJoCo's own message.

    Raises
    ------
    InputError
        Naming the referring file, the reference and the reason.
    """
    from xml.etree import ElementTree

    from ..inputs import read_input

    top = path.parent
    seen: set[Path] = set()
    pending: list[tuple[Path, int]] = [(path, 0)]
    dirs: dict[str, str] = {}
    while pending:
        current, depth = pending.pop()
        try:
            root = ElementTree.fromstring(read_input(current, "MJCF file", MAX_MJCF_BYTES))
        except ElementTree.ParseError:
            continue  # MuJoCo's parser reports it
        for compiler in root.iter("compiler"):
            dirs.update({k: v for k, v in compiler.attrib.items() if k in ("assetdir", "meshdir", "texturedir")})
        for element in root.iter():
            tag = element.tag if isinstance(element.tag, str) else ""
            for attribute in _FILE_ATTRIBUTES.get(tag, ()):
                name = element.get(attribute)
                if not name:
                    continue
                bases = [current.parent, top]
                if tag in _ASSET_DIR:
                    for key in (_ASSET_DIR[tag], "assetdir"):
                        if key in dirs:
                            bases = [top / dirs[key], *bases]
                for candidate in dict.fromkeys(base / name for base in bases):
                    if not os.path.lexists(candidate):  # False for a name with a NUL, too
                        continue
                    what = f"MJCF file {str(current)!r}: the <{tag} {attribute}=...> file"
                    checked = check_input_file(candidate, what, MAX_MJCF_BYTES).resolve()
                    if tag == "include" and checked not in seen:
                        seen.add(checked)
                        if depth + 1 > MAX_INCLUDE_DEPTH:
                            raise InputError(f"MJCF file {str(path)!r} nests includes deeper than {MAX_INCLUDE_DEPTH}")
                        pending.append((candidate, depth + 1))


def check_required(
    spec: mujoco.MjSpec, path: str, extra: Iterable[tuple[str, str]] = (), purpose: str | None = None
) -> None:
    """Refuse a spec that lacks an element the plant reads by name (naming its kind and name).

    Parameters
    ----------
    spec : mujoco.MjSpec
    path : str
        The file, for the message.
    extra : iterable of (kind, name)
        Elements a particular plant needs beyond :data:`REQUIRED`; ``kind`` is an
        :class:`mujoco.MjSpec` finder (``"joint"``, ``"geom"``, ``"sensor"``, ...).
    purpose : str, optional
        The plant they are for, named in the message of a missing ``extra`` element.

    Raises
    ------
    InputError
        The first missing element.
    """
    for kind, names in REQUIRED.items():
        for name in names:
            if getattr(spec, kind)(name) is None:
                raise InputError(f"MJCF file {path!r} lacks the {kind} named {name!r}")
    for kind, name in extra:
        if getattr(spec, kind)(name) is None:
            why = f" ({purpose})" if purpose else ""
            raise InputError(f"MJCF file {path!r} lacks the {kind} named {name!r}{why}")


# Kind (MuJoCo sensor type) and dimension of every sensor the plants read by name, and
# the kind of every joint they address: a model whose element of that name is of another
# kind would be read at the wrong addresses (e.g. a scalar ``chassis_acc`` whose z
# component the plant takes two places further on, in another sensor).
SENSOR_KINDS = {
    "z_s": ("jointpos", 1),
    "zd_s": ("jointvel", 1),
    "chassis_acc": ("accelerometer", 3),
    "z_u": ("jointpos", 1),
    "zd_u": ("jointvel", 1),
    "hub_acc": ("accelerometer", 3),
    "susp_defl": ("tendonpos", 1),
    "force": ("actuatorfrc", 1),
    "z_p": ("jointpos", 1),
    "zd_p": ("jointvel", 1),
    "shaker_acc": ("accelerometer", 3),
    "shaker_force": ("jointactuatorfrc", 1),
    "tire_defl": ("tendonpos", 1),
    "tire_defl_rate": ("tendonvel", 1),
    "tire_contact": ("contact", None),
    "speed": ("jointvel", 1),
}
SLIDE_JOINTS = ("chassis_z", "hub_z", "shaker_z", "carriage_x", "tire_z")
_SENSOR_TYPE = {
    "jointpos": mujoco.mjtSensor.mjSENS_JOINTPOS,
    "jointvel": mujoco.mjtSensor.mjSENS_JOINTVEL,
    "accelerometer": mujoco.mjtSensor.mjSENS_ACCELEROMETER,
    "tendonpos": mujoco.mjtSensor.mjSENS_TENDONPOS,
    "tendonvel": mujoco.mjtSensor.mjSENS_TENDONVEL,
    "actuatorfrc": mujoco.mjtSensor.mjSENS_ACTUATORFRC,
    "jointactuatorfrc": mujoco.mjtSensor.mjSENS_JOINTACTFRC,
    "contact": mujoco.mjtSensor.mjSENS_CONTACT,
}


def check_kinds(m: mujoco.MjModel, path: str | Path) -> None:
    """Refuse a compiled model whose named sensors or joints are of another kind or size
    than :data:`SENSOR_KINDS` and :data:`SLIDE_JOINTS` say (naming the element)."""
    for name, (kind, dim) in SENSOR_KINDS.items():
        i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, name)
        if i < 0:
            continue
        got, got_dim = int(m.sensor_type[i]), int(m.sensor_dim[i])
        if got != _SENSOR_TYPE[kind] or (dim is not None and got_dim != dim):
            got_kind = mujoco.mjtSensor(got).name.removeprefix("mjSENS_").lower()
            raise InputError(
                f"MJCF file {str(path)!r}: sensor {name!r} must be a {kind} sensor"
                f"{f' of dimension {dim}' if dim is not None else ''}, not a {got_kind} of dimension {got_dim}"
            )
    for name in SLIDE_JOINTS:
        i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        if i >= 0 and int(m.jnt_type[i]) != mujoco.mjtJoint.mjJNT_SLIDE:
            raise InputError(f"MJCF file {str(path)!r}: joint {name!r} must be a slide joint")


def compile_spec(spec: mujoco.MjSpec, path: str | Path) -> mujoco.MjModel:
    """Compile an edited spec and check its elements' kinds (:func:`check_kinds`).

    MuJoCo's compiler errors become an :class:`InputError`.
    """
    try:
        model = spec.compile()
    except Exception as exc:
        raise InputError(f"MJCF file {str(path)!r} does not compile: {str(exc).strip().splitlines()[0]}") from None
    check_kinds(model, path)
    return model


def has_sensor(m: mujoco.MjModel, name: str) -> bool:
    """Whether the compiled model has a sensor of this name."""
    return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, name) >= 0
