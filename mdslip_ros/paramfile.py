"""Check ``--params-file`` YAML files before rcl parses them.

rcl reads a params file inside ``rclpy.init``: a malformed one ends in a traceback with a
cryptic message (``Error parsing a event near line 0``), and an empty file, a misspelt
parameter or a repeated key pass silently.  :func:`check_args` checks every
``--params-file`` of the ROS arguments first and raises :class:`ParamsFileError`
(``<file>:<line>: <what is wrong>``) for a file that is not UTF-8 text, not YAML, larger
than :data:`MAX_BYTES`, empty, not shaped ``<node>: {ros__parameters: {...}}``, or that
holds a duplicate key, a node or parameter no node of the stack declares, a value of the
wrong type, a non-finite number, a value outside the declared range or a string outside
the declared choices.  Types, ranges and choices are the nodes' declared ones
(:class:`mdslip_ros.params.Spec`, whose ``descriptor()`` rclpy declares).
"""
from __future__ import annotations

import math
import sys

from .specs import node_specs

MAX_BYTES = 1 << 20  #: larger params files are refused (config/hopper.yaml is ~5 KB)
#: parameters rclpy declares on every node
BUILTIN = {"use_sim_time": False, "start_type_description_service": True}
#: plain scalars rcl's YAML parser reads as booleans (YAML 1.1), besides true / false
RCL_BOOLS = {s: v for v, words in ((True, "true yes on"), (False, "false no off"))
             for w in words.split() for s in (w, w.capitalize(), w.upper())}


class ParamsFileError(ValueError):
    """A params file refused: the message names the file and the line."""

    def __init__(self, path, line: int | None, problem: str):
        where = f"{path}:{line}" if line else f"{path}"
        super().__init__(f"{where}: {problem}")


def params_files(argv) -> list[str]:
    """The FILE of every ``--params-file FILE`` inside the ``--ros-args`` part of ``argv``."""
    files, ros = [], False
    for i, tok in enumerate(argv):
        if tok == "--ros-args":
            ros = True
        elif tok == "--":
            ros = False
        elif ros and tok == "--params-file" and i + 1 < len(argv):
            files.append(argv[i + 1])
    return files


def cli_parameters(argv) -> dict:
    """{name: value} of every ``-p name:=value`` (``--param``) in the ``--ros-args`` part of
    ``argv`` that no later ``--params-file`` follows.

    The later argument wins, as rcl orders them; rclpy alone lets a node-specific entry of
    a params file (``/**/simulator: ...``) outrank a ``-p`` given after the file, so the
    executables pass these as explicit parameter overrides.  A ``-p`` followed by a
    ``--params-file`` is left to rcl (the file, the later argument, wins); node-prefixed
    ``-p node:name:=value`` too."""
    from rclpy.parameter import get_parameter_value, parameter_value_to_python
    found, ros = {}, False
    for i, tok in enumerate(argv):
        if tok == "--ros-args":
            ros = True
        elif tok == "--":
            ros = False
        elif ros and tok == "--params-file":
            found.clear()  # a later file outranks the -p before it
        elif ros and tok in ("-p", "--param") and i + 1 < len(argv) and ":=" in argv[i + 1]:
            name, value = argv[i + 1].split(":=", 1)
            if ":" not in name:
                found[name] = parameter_value_to_python(get_parameter_value(value))
    return found


def check_args(argv) -> None:
    """:func:`check_file` for every ``--params-file`` in ``argv``."""
    specs = None
    for path in params_files(argv):
        specs = specs or node_specs()
        check_file(path, specs)


def args_ok(prog: str, argv) -> bool:
    """:func:`check_args` for an entry point: False (the reason printed to stderr as
    ``<prog>: <file>:<line>: ...``, no traceback) if a params file is refused."""
    try:
        check_args(argv)
    except ParamsFileError as e:
        print(f"{prog}: {e}", file=sys.stderr)
        return False
    return True


def check_file(path, specs: dict | None = None) -> None:
    """Raise :class:`ParamsFileError` unless ``path`` is a params file every node of the
    stack accepts as written (``specs``: :func:`node_specs`)."""
    specs = specs or node_specs()
    doc = _load(path)
    if not isinstance(doc, dict):
        got = "a list" if isinstance(doc, list) else f"the scalar {doc!r}"
        raise ParamsFileError(path, 1, "expected node sections (<node>: {ros__parameters: "
                              f"{{...}}}}), got {got}")
    for key in doc:
        line = _line(doc, key)
        nodes = _nodes_of(str(key), specs, path, line)
        section = doc[key]
        if not isinstance(section, dict) or list(section) != ["ros__parameters"]:
            raise ParamsFileError(path, line, f"node section {key!r} must hold exactly one "
                                  "key, ros__parameters")
        params = section["ros__parameters"]
        if not isinstance(params, dict) or not params:
            raise ParamsFileError(path, _line(section, "ros__parameters"),
                                  f"ros__parameters of {key!r} must be a non-empty mapping")
        seen = {}
        for name, value, line in _flatten(params):
            if name in seen:  # e.g. ``a.b: 1`` and ``a: {b: 2}``
                raise ParamsFileError(path, line, f"parameter {name} is set twice in "
                                      f"{key!r} (first on line {seen[name]})")
            seen[name] = line
            _check_param(path, line, str(key), nodes, specs, name, value)


# -- reading --------------------------------------------------------------------------------
def _load(path):
    from ruamel.yaml import YAML
    from ruamel.yaml.error import MarkedYAMLError, YAMLError
    try:
        with open(path, "rb") as f:  # at most MAX_BYTES + 1 (a device or a FIFO never ends)
            data = f.read(MAX_BYTES + 1)
    except OSError as e:
        raise ParamsFileError(path, None, f"cannot read the file ({e.strerror})") from None
    if len(data) > MAX_BYTES:
        raise ParamsFileError(path, None, f"more than {MAX_BYTES} bytes; params files are "
                              f"limited to {MAX_BYTES} bytes")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ParamsFileError(path, data[:e.start].count(b"\n") + 1,
                              f"not UTF-8 text (byte {e.start})") from None
    try:
        doc = YAML(typ="rt").load(text)
    except MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        problem = " ".join(p for p in (e.context, e.problem) if p)
        raise ParamsFileError(path, mark.line + 1 if mark else None,
                              f"not valid YAML: {problem}") from None
    except YAMLError as e:
        raise ParamsFileError(path, None, f"not valid YAML: {e}") from None
    if doc is None:
        raise ParamsFileError(path, None, "the file holds no parameters (empty)")
    return doc


def _line(mapping, key) -> int | None:
    """1-based line of ``key`` in a ruamel mapping."""
    try:
        return mapping.lc.key(key)[0] + 1
    except (AttributeError, KeyError, TypeError):
        return None


def _flatten(params, prefix: str = ""):
    """(dotted name, value, line) of every parameter of a ros__parameters mapping."""
    for key, value in params.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            yield from _flatten(value, name + ".")
        else:
            yield name, value, _line(params, key)


# -- checking -------------------------------------------------------------------------------
def _nodes_of(key: str, specs: dict, path, line) -> list[str]:
    """The nodes a section key (``terrain``, ``/h1/terrain``, ``/**``, ``/**/terrain``)
    applies to."""
    name = key.rstrip("/").rsplit("/", 1)[-1]
    if name in ("*", "**"):
        return list(specs)
    if name not in specs:
        raise ParamsFileError(path, line, f"node section {key!r}: no node {name!r} in this "
                              f"stack (nodes: {', '.join(specs)})")
    return [name]


def _check_param(path, line, key, nodes, specs, name, value):
    if name.startswith("qos_overrides."):
        return  # per-topic QoS (checked by rclpy against the declared entities)
    if name in BUILTIN:
        return _check_value(path, line, name, value, _builtin(name))
    declared = [specs[n][name] for n in nodes if name in specs[n]]
    if not declared:
        where = f"node {nodes[0]}" if len(nodes) == 1 else "any node"
        raise ParamsFileError(path, line, f"unknown parameter {name!r} in section {key!r}: "
                              f"{where} declares no such parameter")
    for spec in declared:
        _check_value(path, line, name, value, spec)


def _builtin(name: str):
    from .params import Spec
    return Spec(name, BUILTIN[name], "rclpy built-in")


def _check_value(path, line, name, value, spec):
    """Type, finiteness, declared range and choices of one value."""
    value = _as_rcl(value, spec)
    want = type(spec.default)
    if isinstance(spec.default, list):
        ok = isinstance(value, list) and all(isinstance(v, str) for v in value)
    elif want is float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    else:
        ok = type(value) is want
    if not ok:
        raise ParamsFileError(path, line, f"parameter {name} must be {_kind(spec)}, got "
                              f"{value!r}")
    if spec.choices and value not in spec.choices:
        raise ParamsFileError(path, line, f"parameter {name} must be one of "
                              f"{list(spec.choices)}, got {value!r}")
    lo, hi = _range(spec)
    if want is float and not math.isfinite(value) and lo is None:
        raise ParamsFileError(path, line, f"parameter {name} = {value!r} is not finite")
    if lo is not None and not (math.isfinite(value) and lo <= value <= hi):
        what = "is not finite" if not math.isfinite(value) else "is outside its range"
        raise ParamsFileError(path, line, f"parameter {name} = {value!r} {what}: allowed "
                              f"[{lo:g}, {hi:g}] ({spec.description})")


def _as_rcl(value, spec):
    """``value`` as rcl will type it: ruamel's scalar subclasses as plain Python values, and
    the YAML 1.1 booleans rcl accepts (``yes``, ``on``, ...) for a bool parameter."""
    if isinstance(value, bool):
        return bool(value)
    if isinstance(value, int):
        return int(value)
    if isinstance(value, float):
        return float(value)
    if isinstance(value, str):
        return RCL_BOOLS.get(value, str(value)) if isinstance(spec.default, bool) else str(value)
    if isinstance(value, list):
        return [_as_rcl(v, spec) for v in value]
    return value


def _range(spec):
    """(lo, hi) of the declared descriptor's range, (None, None) if it has none."""
    d = spec.descriptor()
    r = d.floating_point_range or d.integer_range
    return (r[0].from_value, r[0].to_value) if r else (None, None)


def _kind(spec) -> str:
    if isinstance(spec.default, bool):
        return "true or false"
    if isinstance(spec.default, list):
        return "a list of strings"
    return {int: "an integer", float: "a number", str: "a string"}[type(spec.default)]
