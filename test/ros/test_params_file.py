"""``--params-file`` checks (mdslip_ros.paramfile): every malformed file is refused with
the file, the line and the reason, before rcl sees it; the entry points exit 1 without a
traceback and change nothing."""
import pytest

rclpy = pytest.importorskip("rclpy")
pytestmark = pytest.mark.ros

from mdslip_ros import paramfile  # noqa: E402
from mdslip_ros.paramfile import ParamsFileError, check_file  # noqa: E402

from .ros_procs import executable  # noqa: E402

T = "terrain:\n  ros__parameters:\n"
#: case -> (file content, line named, words the message must hold)
MALFORMED = {
    "empty": (b"", None, ["empty"]),
    "binary": (b"terrain:\n\xff\xfe\x00\x81garbage", 2, ["not UTF-8"]),
    "huge": (T.encode() + b"".join(b"    flat_height: 1.0\n" for _ in range(60000)), None,
             ["limited to"]),
    "nan": (T + "    flat_height: .nan\n", 3, ["flat_height", "not finite", "[-1000, 1000]"]),
    "inf": (T + "    profile_length: .inf\n", 3, ["profile_length", "not finite"]),
    "wrong_type": (T + "    flat_height: high\n", 3, ["flat_height", "must be a number"]),
    "float_for_int": (T + "    terrain_number: 2.5\n", 3, ["terrain_number", "an integer"]),
    "string_for_bool": ("simulator:\n  ros__parameters:\n    reset_on_fall: maybe\n", 3,
                        ["reset_on_fall", "true or false"]),
    "out_of_range": (T + "    flat_height: 5000.0\n", 3,
                     ["flat_height", "outside its range", "[-1000, 1000]"]),
    "int_out_of_range": (T + "    terrain_number: 9\n", 3, ["terrain_number", "[1, 7]"]),
    "bad_choice": (T + "    terrain: moon\n", 3, ["terrain", "paper", "moon"]),
    "unknown_key": (T + "    rest_length: 1.0\n    flat_hieght: 1.0\n", 4,
                    ["flat_hieght", "no such parameter"]),
    "unknown_wildcard_key": ("/**:\n  ros__parameters:\n    mas: 1.0\n", 3, ["mas", "any node"]),
    "unknown_node": ("planer:\n  ros__parameters:\n    target_z: 1.0\n", 1, ["planer"]),
    "duplicate_key": (T + "    flat_height: 1.0\n    flat_height: 2.0\n", 4,
                      ["duplicate key", "flat_height"]),
    "duplicate_node": (T + "    flat_height: 1.0\n" + T + "    flat_height: 2.0\n", 4,
                       ["duplicate key", "terrain"]),
    "duplicate_dotted_name": ("/**:\n  ros__parameters:\n    qos_overrides./a.publisher.depth: 5"
                              "\n    qos_overrides:\n      /a:\n        publisher:\n"
                              "          depth: 6\n", 7, ["set twice", "line 3"]),
    "syntax": (T + "    flat_height: [1.0\n", 4, ["not valid YAML"]),
    "no_ros__parameters": ("terrain:\n  flat_height: 1.0\n", 1, ["ros__parameters"]),
    "empty_ros__parameters": ("terrain:\n  ros__parameters:\n", 2, ["non-empty mapping"]),
    "top_level_list": ("- 1\n- 2\n", 1, ["a list"]),
    "top_level_scalar": ("hello\n", 1, ["scalar"]),
}


def _write(tmp_path, content) -> str:
    f = tmp_path / "params.yaml"
    (f.write_bytes if isinstance(content, bytes) else f.write_text)(content)
    return str(f)


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_params_file_is_refused_naming_file_and_line(tmp_path, case):
    content, line, words = MALFORMED[case]
    path = _write(tmp_path, content)
    with pytest.raises(ParamsFileError) as e:
        check_file(path)
    text = str(e.value)
    assert text.startswith(f"{path}:{line}: " if line else f"{path}: "), text
    for w in words:
        assert w in text, text


def test_missing_params_file_is_refused(tmp_path):
    with pytest.raises(ParamsFileError, match="cannot read"):
        check_file(str(tmp_path / "nope.yaml"))


def test_endless_params_file_is_refused():
    """A device that never ends is read only up to the size limit."""
    with pytest.raises(ParamsFileError, match="limited to"):
        check_file("/dev/zero")


@pytest.mark.parametrize("content", [
    T + "    rest_length: 2\n    profile_length: 10\n",  # integers for float parameters
    "simulator:\n  ros__parameters:\n    reset_on_fall: yes\n    autostart: Off\n",  # rcl bools
    "/**/simulator:\n  ros__parameters:\n    qos_overrides:\n      /hopper/joint_states:\n"
    "        publisher:\n          depth: 5\n    use_sim_time: true\n",
    "/h1/stance_controller:\n  ros__parameters:\n    hip_mode: effort\n",
    "/**:\n  ros__parameters:\n    mass: 12.5\n",
], ids=["int_for_float", "yaml11_bools", "qos_overrides_and_use_sim_time", "namespaced",
        "wildcard"])
def test_good_params_files_pass(tmp_path, content):
    check_file(_write(tmp_path, content))


def test_the_shipped_config_passes():
    from .test_time_and_params import REPO
    check_file(str(REPO / "config" / "hopper.yaml"))


def test_ranges_come_from_the_declared_descriptors(tmp_path, monkeypatch):
    """One source of truth: narrowing a Spec's range narrows what the checker accepts."""
    import dataclasses

    from mdslip_ros import terrain_node
    specs = paramfile.node_specs()
    specs["terrain"]["flat_height"] = dataclasses.replace(
        specs["terrain"]["flat_height"], lo=-1.0, hi=1.0)
    with pytest.raises(ParamsFileError, match=r"\[-1, 1\]"):
        check_file(_write(tmp_path, T + "    flat_height: 2.0\n"), specs)
    assert terrain_node.SPECS  # the real specs are untouched
    check_file(_write(tmp_path, T + "    flat_height: 2.0\n"))


def test_params_files_found_only_in_ros_args():
    argv = ["--out", "x", "--ros-args", "-p", "a:=1", "--params-file", "a.yaml", "--",
            "--params-file", "not_ros.yaml", "--ros-args", "--params-file", "b.yaml"]
    assert paramfile.params_files(argv) == ["a.yaml", "b.yaml"]


@pytest.mark.parametrize("entry", ["terrain", "stack"])
def test_entry_point_main_refuses_before_rcl_and_changes_nothing(tmp_path, capsys, entry):
    """main() returns 1 with the file and line on stderr; the stack creates no output dir."""
    from mdslip_ros import stack, terrain_node
    path = _write(tmp_path, T + "    flat_height: 5000.0\n")
    out = tmp_path / "out"
    if entry == "stack":
        status = stack.main(["--out", str(out), "--ros-args", "--params-file", path])
    else:
        status = terrain_node.main(["terrain", "--ros-args", "--params-file", path])
    err = capsys.readouterr().err
    assert status == 1 and f"{path}:3: parameter flat_height = 5000.0" in err, err
    assert "Traceback" not in err and not out.exists()


@pytest.mark.slow
@pytest.mark.parametrize("case", ["binary", "duplicate_key", "out_of_range"])
@pytest.mark.parametrize("exe", ["stance_controller", "stack"])
def test_console_scripts_exit_1_without_a_traceback(tmp_path, exe, case):
    import subprocess
    content, line, words = MALFORMED[case]
    path = _write(tmp_path, content.replace(b"terrain", b"stance_controller") if isinstance(
        content, bytes) else content.replace("terrain", "stance_controller").replace(
        "flat_height", "theta_td_default").replace("5000.0", "3.0"))
    args = ["--out", str(tmp_path / "out")] if exe == "stack" else []
    run = subprocess.run([str(executable(exe)), *args, "--ros-args", "--params-file", path],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 1, run.stderr
    assert f"{path}:{line}: " in run.stderr and "Traceback" not in run.stderr, run.stderr


# -- property: what the checker accepts, rcl and rclpy accept too -------------------------------
def _terrain_values():
    from hypothesis import strategies as st

    from mdslip_ros.terrain_node import SPECS
    specs = {s.name: s for s in SPECS}
    value = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10, 10**7),
                      st.booleans(), st.sampled_from(["paper", "flat", "csv", "moon", ""]))

    def near(s):  # values near the declared range (inside and just outside) or anything
        if s.lo is None:
            return value
        inside = (st.integers(int(s.lo), int(s.hi)) if not s.is_float
                  else st.floats(s.lo, s.hi))
        return st.one_of(inside, st.just(s.hi * 2 + 1), value)
    names = st.sampled_from(sorted(n for n in specs if n not in ("csv_path", "terrain")))
    return st.dictionaries(names, names.flatmap(lambda n: near(specs[n])), min_size=1,
                           max_size=4)


def test_what_the_checker_accepts_rclpy_accepts(tmp_path):
    """Hypothesis: terrain parameter sets near and beyond the declared ranges, written as YAML;
    a file the checker accepts starts a terrain node without a ParameterException (types and
    ranges agree with the descriptors rclpy enforces), a refused one names a line."""
    import io

    from hypothesis import HealthCheck, given, settings
    from rclpy.exceptions import ParameterException
    from ruamel.yaml import YAML

    from mdslip_ros.terrain_node import TerrainNode
    path = tmp_path / "p.yaml"
    accepted = []

    @settings(max_examples=40, deadline=None, derandomize=True, database=None,
              suppress_health_check=list(HealthCheck))
    @given(_terrain_values())
    def one_file(values):
        out = io.StringIO()
        YAML().dump({"terrain": {"ros__parameters": {"terrain": "flat", **values}}}, out)
        path.write_text(out.getvalue())
        try:
            check_file(str(path))
        except ParamsFileError as e:
            assert str(e).startswith(f"{path}:"), e
            return
        accepted.append(values)
        ctx = rclpy.Context()
        rclpy.init(args=["terrain", "--ros-args", "--params-file", str(path)], context=ctx)
        try:
            TerrainNode(context=ctx).destroy_node()
        except ParameterException as e:
            raise AssertionError(f"checker accepted, rclpy refused: {e}\n{out.getvalue()}") from e
        except ValueError:  # a configuration the node refuses (e.g. too many samples)
            pass
        finally:
            rclpy.shutdown(context=ctx)
    one_file()
    assert accepted, "no generated file was accepted: the property was not exercised"


def test_cli_parameters_later_argument_wins():
    argv = ["x", "--ros-args", "-p", "a:=1", "--params-file", "f.yaml", "-p", "b:=2.5",
            "-p", "c:=true", "-p", "node:d:=1", "--", "-p", "e:=3"]
    assert paramfile.cli_parameters(argv) == {"b": 2.5, "c": True}


def test_p_after_params_file_wins_over_the_shipped_config(tmp_path):
    """``simulator --ros-args --params-file config/hopper.yaml -p real_time_factor:=1.0``
    runs with real_time_factor 1.0 (rclpy alone keeps the file's node-specific 0.0); a
    ``-p`` *before* the file loses to it (the later argument wins).  Read back through the
    node's parameter service from this process."""
    from pathlib import Path

    from rcl_interfaces.srv import GetParameters
    from rclpy.node import Node
    from rclpy.parameter import parameter_value_to_python

    from .ros_procs import Proc, ros_context, spin_until
    config = Path(__file__).resolve().parents[2] / "config" / "hopper.yaml"
    args = [executable("simulator"), "--ros-args", "-p", "command_timeout:=0.2",
            "--params-file", config, "-p", "real_time_factor:=1.0", "-p",
            "lockstep_timeout:=5.0", "-p", "autostart:=false"]
    proc = Proc(args, tmp_path / "sim.log")
    with ros_context() as (ctx, executor):
        probe = Node("param_probe", context=ctx)
        executor.add_node(probe)
        try:
            cli = probe.create_client(GetParameters, "/simulator/get_parameters")
            assert spin_until(executor, cli.service_is_ready, 60), proc.output()
            names = ["real_time_factor", "lockstep_timeout", "autostart", "command_timeout",
                     "initial_apex_z"]
            future = cli.call_async(GetParameters.Request(names=names))
            assert spin_until(executor, future.done, 60)
            got = dict(zip(names, (parameter_value_to_python(v)
                                   for v in future.result().values), strict=True))
        finally:
            probe.destroy_node()
            assert proc.stop() == 0, proc.output()
    assert got == {"real_time_factor": 1.0, "lockstep_timeout": 5.0, "autostart": False,
                   "command_timeout": 0.05,  # the file (after that -p) wins
                   "initial_apex_z": 1.5}     # the file's value, no -p


def test_stack_p_after_params_file_wins(tmp_path):
    """``stack --ros-args --params-file config/hopper.yaml -p lockstep_timeout:=7.0``: the
    stack's nodes get the ``-p`` value over the file's node-specific one; the stack's own
    options (here ``--rate`` as control_rate) still rank above both."""
    from pathlib import Path

    from mdslip_ros.stack import Stack
    config = Path(__file__).resolve().parents[2] / "config" / "hopper.yaml"
    argv = ["stack", "--ros-args", "--params-file", str(config), "-p",
            "lockstep_timeout:=7.0", "-p", "control_rate:=250.0"]
    ctx = rclpy.Context()
    rclpy.init(args=argv, context=ctx)
    try:
        st = Stack({"simulator": {"control_rate": 500.0}}, model=None, context=ctx,
                   cli=paramfile.cli_parameters(argv))
        try:
            cfg = st.simulator.cfg
            assert cfg["lockstep_timeout"] == 7.0 and cfg["control_rate"] == 500.0
            assert cfg["initial_apex_z"] == 1.5  # the file's value where nothing overrides it
        finally:
            st.close()
    finally:
        rclpy.shutdown(context=ctx)


def test_robot_parameter_ranges_are_the_ones_robot_params_accepts():
    """The declared SI ranges of the robot are exactly what ``RobotParams`` accepts: each
    bound builds, a value just outside is refused by both (they had drifted: gravity was
    declared [1e-3, 100] while the core accepts [1e-2, 1e3])."""
    import math

    from mdslip_core.units import RobotParams
    from mdslip_ros.params import ROBOT
    specs = {s.name: s for s in ROBOT}
    assert set(specs) == {"mass", "rest_length", "stiffness", "damping", "gravity"}
    for name, s in specs.items():
        for bound in (s.lo, s.hi):
            assert getattr(RobotParams(**{name: bound}), name) == bound
        for outside in (math.nextafter(s.lo, -math.inf), math.nextafter(s.hi, math.inf)):
            with pytest.raises(ValueError, match=name):
                RobotParams(**{name: outside})
