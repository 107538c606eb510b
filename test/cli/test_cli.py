"""The ``mdslip`` command line: help for every subcommand, clear errors, real output."""
import subprocess
import sys

import pytest

from mdslip_core.cli import build_parser, main

SUBCOMMANDS = sorted(build_parser()._subparsers._group_actions[0].choices)


@pytest.mark.parametrize("cmd", SUBCOMMANDS)
def test_every_subcommand_has_help(cmd, capsys):
    with pytest.raises(SystemExit) as exc:
        main([cmd, "--help"])
    assert exc.value.code == 0
    assert "usage: mdslip" in capsys.readouterr().out


def test_hop_symmetric_gait_prints_a_periodic_apex_sequence(tmp_path, capsys):
    assert main(["hop", "--strides", "3", "--out", str(tmp_path)]) == 0
    rows = [line.split() for line in capsys.readouterr().out.splitlines()
            if line.split() and line.split()[0].isdigit()]
    zs = [float(r[1]) for r in rows]
    assert len(zs) == 4 and max(abs(z - 1.2) for z in zs) <= 1e-7  # 8 printed decimals
    assert (tmp_path / "hop.png").stat().st_size > 1000


def test_bad_argument_is_a_clear_error():
    out = subprocess.run([sys.executable, "-m", "mdslip_core.cli", "hop", "--strides", "-2"],
                         capture_output=True, text=True)
    assert out.returncode == 2
    assert "--strides must be in [1, 10000]" in out.stderr


def test_terrains_family_prints_stats_beside_paper_and_plots(tmp_path, capsys):
    assert main(["terrains", "--terrain", "6", "7", "--family", "3", "--seed", "1",
                 "--quick", "--plot", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "6/6 realizations match Table 3" in out
    assert "-0.07099  0.00112  0.00616" in out and "-0.14199  0.00449  0.02465" in out
    assert (tmp_path / "family_terrains.png").stat().st_size > 0
    assert (tmp_path / "family_psd.png").stat().st_size > 0


def test_friction_reports_the_tensile_eq43_liftoffs_and_plots(tmp_path, capsys):
    """``mdslip friction``: per gait kind the share of tensile liftoffs; the symmetric gaits
    (tau_lo = 0) never pull the toe, and the JSON grid agrees with the printed summary."""
    import json
    assert main(["friction", "--n", "3", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    data = json.loads((tmp_path / "friction.json").read_text())
    assert data["summary"]["symmetric"]["tensile_share"] == 0.0
    n_min = [v for row in data["eq43"]["n_min"] for v in row if v == v]
    share = sum(v < 0 for v in n_min) / len(n_min)
    assert data["summary"]["eq43"]["tensile_share"] == share
    assert f"{100 * share:5.1f} %" in out
    assert (tmp_path / "friction.png").stat().st_size > 1000
