"""``mdslip campaign | doa | energy | report``: the Section 5 campaigns and the report.

Results land in ``--out`` (default ``out/reproduction``, ``out/reproduction-quick``
with ``--quick``): one folder of resumable chunks per stage plus ``*.json``
summaries that ``mdslip report`` turns into ``docs/reproduction.md``.
"""
from __future__ import annotations

import argparse
import json
import os
import time
from contextlib import contextmanager
from functools import partial
from pathlib import Path

import numpy as np

from mdslip_core.campaigns import tasks as cp
from mdslip_core.campaigns.runner import run_chunked
from mdslip_core.cli.progress import factory
from mdslip_core.models.contact import check_mu

QUICK = {"grid": (10, 10), "strides": 100, "flat_strides": 100, "deadbeat_strides": 5,
         "doa_grid": (12, 12), "doa_strides": 100}
PAPER = {"grid": (100, 100), "strides": 1000, "flat_strides": 1000, "deadbeat_strides": 10,
         "doa_grid": (60, 60), "doa_strides": 300}


def add_commands(sub) -> None:
    fmt = argparse.HelpFormatter  # defaults are written in the help texts
    p = sub.add_parser("campaign", formatter_class=fmt,
                       help="run the Sect. 5 campaigns: Tables 4-6 (open loop) or 7 (deadbeat)")
    p.add_argument("--table", type=int, required=True, choices=(4, 5, 6, 7),
                   help="4, 5, 6 share one open-loop run; 7 is the deadbeat closed loop")
    _common(p)
    p.add_argument("--strides", type=int, default=None,
                   help="strides on each terrain (paper 1000; --quick 100)")
    p.add_argument("--flat-strides", type=int, default=None,
                   help="further strides on flat ground (paper 1000; --quick 100)")
    p.add_argument("--deadbeat-strides", type=int, default=None,
                   help="strides per closed-loop run (default 10; --quick 5)")
    p.add_argument("--planner", choices=("both",) + cp.PLANNER_MODES, default="both",
                   help="table 7: blind (the paper's), terrain-aware, or both (default)")
    p.add_argument("--terrain-family", type=int, default=None, metavar="K",
                   help="run over K seeded Table 3 realizations of each rough terrain 2-7 "
                        "(issue 9) besides the fixed ones; reports the family's median and "
                        "10-90%% range of every entry and the share of realizations in which "
                        "the paper's claims hold")
    p.add_argument("--seed", type=int, default=0, help="seed of --terrain-family (default 0)")
    p.add_argument("--mu", type=float, default=None,
                   help="unilateral contact with friction coefficient mu in [0, 1000] (issue "
                        "19): gaits, plans and strides must keep N >= 0 and |T| <= mu N "
                        "(default: the paper's bilateral, frictionless contact); default "
                        "folder out/reproduction[-quick]-mu<mu>")
    p.set_defaults(func=run_campaign)

    p = sub.add_parser("doa", formatter_class=fmt,
                       help="domain-of-attraction maps of each model's gait (beyond the paper)")
    _common(p)
    p.add_argument("--gait", type=float, nargs=2, default=cp.DOA_GAIT, metavar=("Z", "YDOT"),
                   help="apex of the periodic gait whose basin is mapped (default 1.5 3.0)")
    p.add_argument("--strides", type=int, default=None,
                   help="flat-ground strides before the convergence test (default 300; quick 100)")
    p.set_defaults(func=run_doa)

    p = sub.add_parser("energy", formatter_class=fmt,
                       help="actuator work and cost of transport of each model's gaits")
    _common(p)
    p.set_defaults(func=run_energy)

    p = sub.add_parser("report", formatter_class=fmt,
                       help="write docs/reproduction.md and figures from saved campaign results")
    p.add_argument("--out", default=None, help="results folder (default out/reproduction, "
                   "or out/reproduction-quick if only that exists)")
    p.add_argument("--doc", default="docs/reproduction.md",
                   help="report to write (default docs/reproduction.md)")
    p.add_argument("--figures", default="docs/figures",
                   help="folder for the figures (default docs/figures)")
    p.set_defaults(func=run_report)


def _common(p) -> None:
    p.add_argument("--quick", action="store_true",
                   help="reduced run: 10 x 10 ICs, 100 + 100 strides, 5 deadbeat strides")
    p.add_argument("--grid", type=int, nargs=2, default=None, metavar=("NZ", "NYDOT"),
                   help="IC grid size (paper 100 100)")
    p.add_argument("--k", type=float, default=cp.PAPER_K,
                   help="dimensionless stiffness (default 36)")
    p.add_argument("--c", type=float, default=cp.PAPER_C,
                   help="dimensionless damping of TD-SLIP and MD-SLIP (default 0.96; SLIP uses 0)")
    p.add_argument("--out", default=None,
                   help="results folder (default out/reproduction[-quick])")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes (default: all cores; 1 = in this process)")
    p.add_argument("--scheduler", default=None,
                   help="address of a Dask scheduler to run the chunks on (needs the dask extra)")
    p.add_argument("--chunk", type=int, default=None, help="rows per chunk (default 1000)")
    p.add_argument("--resume", action=argparse.BooleanOptionalAction, default=True,
                   help="reuse finished chunks of an interrupted run in --out (default: on)")


# -- settings -------------------------------------------------------------------
def settings(args) -> dict:
    """Validated run settings from the command line (paper defaults, --quick sizes)."""
    base = QUICK if args.quick else PAPER
    doa = args.func is run_doa
    s = {"quick": bool(args.quick), "k": _positive("--k", args.k, 0.0, strict=True),
         "c": _positive("--c", args.c, 0.0)}
    s["grid"] = tuple(args.grid) if args.grid else base["doa_grid" if doa else "grid"]
    for name, v in zip(("--grid NZ", "--grid NYDOT"), s["grid"], strict=True):
        if not 1 <= v <= 1000:
            raise ValueError(f"{name} must be in [1, 1000], got {v}")
    wanted = {"strides": "doa_strides" if doa else "strides", "flat_strides": "flat_strides",
              "deadbeat_strides": "deadbeat_strides"}
    for key, default in wanted.items():
        v = getattr(args, key, None)
        v = base[default] if v is None else v
        flag = "--" + key.replace("_", "-")
        if not 1 <= v <= 100000:
            raise ValueError(f"{flag} must be in [1, 100000], got {v}")
        s[key] = int(v)
    for flag, v in (("--workers", args.workers), ("--chunk", args.chunk)):
        if v is not None and v < 1:
            raise ValueError(f"{flag} must be >= 1, got {v}")
    if getattr(args, "mu", None) is not None:  # only then: the paper runs' settings unchanged
        s["mu"] = check_mu(args.mu)
    return s


def _mu_kw(s) -> dict:
    """{"mu": mu} for a run with --mu (tasks and chunk configs), else {}."""
    return {"mu": s["mu"]} if "mu" in s else {}


def _positive(flag, v, lo, strict=False):
    if not np.isfinite(v) or v < lo or (strict and v == lo):
        raise ValueError(f"{flag} must be finite and {'>' if strict else '>='} {lo}, got {v}")
    return float(v)


def out_dir(args) -> Path:
    mu = getattr(args, "mu", None)
    tag = "" if mu is None else f"-mu{mu:g}"
    return Path(args.out or ("out/reproduction-quick" if args.quick else "out/reproduction")
                + tag)


@contextmanager
def executor(args):
    """None (the runner's own process pool) or a Dask executor for ``--scheduler``."""
    if args.scheduler is None:
        yield None
        return
    try:
        from distributed import Client
    except ImportError:
        raise ValueError("--scheduler needs dask[distributed]: pip install 'mdslip_ros[dask]'") \
            from None
    with Client(args.scheduler) as client:
        yield client.get_executor()


def _run(args, name, task, table, config, desc, ex):
    """One chunked stage; its loaded/computed chunk counts go to ``args.chunk_stats[name]``
    (this invocation only)."""
    stats = vars(args).setdefault("chunk_stats", {}).setdefault(name, {})
    return run_chunked(task, table, chunk_size=args.chunk or 1000, out_dir=out_dir(args) / name,
                       config=config, executor=ex, workers=args.workers, resume=args.resume,
                       desc=desc, stats=stats, progress=factory())


def _save(path: Path, summary: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(summary, indent=1, default=_json))
    print(f"wrote {path}")


def _json(v):
    if isinstance(v, (np.integer, np.floating)):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    raise TypeError(type(v))


# -- stages ---------------------------------------------------------------------
def gaits(args, s, ex) -> dict:
    """Fixed-point controls of every model at every IC (stage shared by the campaigns)."""
    z, yd = cp.ic_grid(*s["grid"])
    table = {"model": np.repeat(np.arange(len(cp.MODELS)), z.size),
             "z0": np.tile(z, len(cp.MODELS)), "ydot0": np.tile(yd, len(cp.MODELS))}
    cfg = {"stage": "gaits", "k": s["k"], "c": s["c"], "grid": s["grid"], **_mu_kw(s)}
    res = _run(args, "gaits", partial(cp.gait_controls_task, k=s["k"], c=s["c"], **_mu_kw(s)),
               table, cfg, "fixed points", ex)
    out = {}
    for m, name in enumerate(cp.MODELS):
        sel = table["model"] == m
        out[name] = {"z0": table["z0"][sel], "ydot0": table["ydot0"][sel],
                     **{key: v[sel] for key, v in res.items()}}
    return out


def run_campaign(args) -> int:
    s = settings(args)
    t0 = time.perf_counter()
    if getattr(args, "terrain_family", None) is not None:
        if "mu" in s:
            raise ValueError("--mu is not supported with --terrain-family yet")
        return _run_family(args, s, t0)
    with executor(args) as ex:
        if args.table == 7:  # the planner needs no gait: it solves every stride itself
            summary = _deadbeat(args, s, ex)
        else:
            g = gaits(args, s, ex)
            t_gaits = time.perf_counter() - t0
            summary = _open_loop(args, s, ex, g)
            summary.update(gait_seconds=t_gaits, fixed_points=_fp_summary(g))
    summary.update(settings=s, seconds=time.perf_counter() - t0,
                   workers=args.workers or os.cpu_count(),
                   chunks=dict(vars(args).get("chunk_stats", {})))
    name = "deadbeat.json" if args.table == 7 else "open_loop.json"
    _save(out_dir(args) / name, summary)
    _print_tables(summary, args.table)
    return 0


def _run_family(args, s, t0) -> int:
    """Tables 4-6 (one open-loop run) or 7 over the issue 9 terrain family."""
    from mdslip_core.campaigns import family as fam
    K, seed = int(args.terrain_family), int(args.seed)
    if not 1 <= K <= 1000 or seed < 0:
        raise ValueError(f"--terrain-family must be in [1, 1000] and --seed >= 0, got {K}, "
                         f"{seed}")
    out = out_dir(args)
    tag = f"family_K{K}_seed{seed}"
    info = _family_info(K, seed)
    with executor(args) as ex:
        if args.table == 7:
            mode = "blind" if args.planner == "both" else args.planner
            z, yd = cp.ic_grid(*s["grid"])
            table = fam.family_deadbeat_table(z, yd, K)
            cfg = {"stage": f"{tag}_deadbeat_{mode}", "family": [K, seed],
                   **{k: s[k] for k in ("k", "c", "grid", "deadbeat_strides")}}
            task = partial(cp.deadbeat_task, k=s["k"], c=s["c"], n_strides=s["deadbeat_strides"],
                           mode=mode, family_seed=seed)
            res = _run(args, f"{tag}_deadbeat_{mode}", task, table, cfg,
                       f"family deadbeat ({mode})", ex)
            np.savez_compressed(out / f"{tag}_deadbeat_{mode}.npz", **table, **res)
            summary = fam.family_deadbeat_summary(table, res, K)
            summary["planner"] = mode
            name = f"{tag}_deadbeat.json"
        else:
            g = gaits(args, s, ex)
            table = fam.family_open_loop_table(g, K)
            cfg = {"stage": f"{tag}_open_loop", "family": [K, seed],
                   **{k: s[k] for k in ("k", "c", "grid", "strides", "flat_strides")}}
            task = partial(cp.open_loop_task, k=s["k"], c=s["c"], n_rough=s["strides"],
                           n_flat=s["flat_strides"], family_seed=seed)
            res = _run(args, f"{tag}_open_loop", task, table, cfg, "family open loop", ex)
            np.savez_compressed(out / f"{tag}_open_loop.npz", **table, **res)
            summary = fam.family_open_loop_summary(table, res, K)
            longest = float(np.nanmax(res["y_rough"], initial=0.0))
            summary["longest_run_r0"] = longest
            from mdslip_core.cli.figures import family_figure
            data = fam.failure_vs_shape(table, res, info)
            summary["figure"] = str(family_figure(data, out / f"{tag}_failure_vs_shape.png"))
            name = f"{tag}_open_loop.json"
    summary.update(settings=s, seed=seed, seconds=time.perf_counter() - t0,
                   workers=args.workers or os.cpu_count(),
                   terrains={f"{t}#{r}": {"dominant_wavelength": lam, "period": P}
                             for (t, r), (lam, P) in info.items()},
                   chunks=dict(vars(args).get("chunk_stats", {})))
    _save(out / name, summary)
    print(format_family_summary(summary, args.table))
    return 0


def _family_info(K, seed) -> dict:
    """{(terrain, realization): (dominant wavelength, period)}, -1 = the fixed terrain."""
    from mdslip_core.campaigns.common import campaign_terrain
    from mdslip_core.terrain.family import dominant_wavelength
    info = {}
    for t in range(2, 8):
        for r in range(-1, K):
            terr = campaign_terrain(t, r, seed)
            lam = getattr(terr, "dominant_wavelength", None) or dominant_wavelength(terr)
            info[(t, r)] = (float(lam), float(terr.period))
    return info


def format_family_summary(summary, table: int) -> str:
    """The family tables as text: paper | fixed | median [p10, p90] | inside."""
    lines = []
    if table == 7:
        lines.append(f"Table 7 over the terrain family (K = {summary['K']}, "
                     f"{summary['planner']} planner): mean P_a [%] of clean runs")
        for name, row in summary["entries"].items():
            for t, c in row.items():
                a = c["P_a"]
                lines.append(f"  {name:8s} T{t}: paper {a['paper']:.3g}  fixed {a['fixed']:.3g}"
                             f"  family {a['median']:.3g} [{a['p10']:.3g}, {a['p90']:.3g}]"
                             f"  {'inside' if a['inside'] else 'outside'}  unconverged "
                             f"{c['unconverged']['median']:.1f}%")
    else:
        for key in ("4", "5", "6"):
            lines.append(f"Table {key} over the terrain family (K = {summary['K']}) [%]")
            for name, row in summary["entries"][key].items():
                for t, e in row.items():
                    lines.append(f"  {name:8s} T{t}: paper {e['paper']:6.2f}  fixed "
                                 f"{e['fixed']:6.2f}  family {e['median']:6.2f} "
                                 f"[{e['p10']:6.2f}, {e['p90']:6.2f}]  "
                                 f"{'inside' if e['inside'] else 'outside'}")
    for label, c in summary["claims"].items():
        lines.append(f"claim {label}: holds in {c['holds']}/{c['cases']} (terrain, "
                     f"realization) cases = {100 * c['share']:.0f}%")
    return "\n".join(lines)


def _fp_summary(g) -> dict:
    return {name: {"found": 100.0 * float(np.mean(np.isfinite(v["theta_td"]))),
                   "stable": 100.0 * float(np.mean(v["rho"] < 1.0 - 1e-9))}
            for name, v in g.items()}


def _open_loop(args, s, ex, g) -> dict:
    table = cp.open_loop_table(g)
    cfg = {"stage": "open_loop", **{k: s[k] for k in ("k", "c", "grid", "strides",
                                                      "flat_strides")}, **_mu_kw(s)}
    task = partial(cp.open_loop_task, k=s["k"], c=s["c"], n_rough=s["strides"],
                   n_flat=s["flat_strides"], **_mu_kw(s))
    t0 = time.perf_counter()
    res = _run(args, "open_loop", task, table, cfg, "open loop", ex)
    np.savez_compressed(out_dir(args) / "open_loop.npz", **table, **res)
    return {"tables": cp.open_loop_tables(table, res), "open_loop_seconds":
            time.perf_counter() - t0, "failure_codes": _codes(table, res["fail1"])}


def _codes(table, fail) -> dict:
    """Counts of each failure code per model (open loop: phase 1), for the report."""
    out = {}
    for m, name in enumerate(cp.MODELS):
        vals, counts = np.unique(fail[table["model"] == m], return_counts=True)
        out[name] = {int(v): int(n) for v, n in zip(vals, counts, strict=True)}
    return out


def _deadbeat(args, s, ex) -> dict:
    z, yd = cp.ic_grid(*s["grid"])
    table = cp.deadbeat_table(z, yd)
    summary = {"tables": {}, "deadbeat_seconds": {}, "failure_codes": {}}
    modes = cp.PLANNER_MODES if args.planner == "both" else (args.planner,)
    for mode in modes:
        cfg = {"stage": f"deadbeat_{mode}", **{k: s[k] for k in ("k", "c", "grid",
                                                               "deadbeat_strides")}, **_mu_kw(s)}
        task = partial(cp.deadbeat_task, k=s["k"], c=s["c"], n_strides=s["deadbeat_strides"],
                       mode=mode, **_mu_kw(s))
        t0 = time.perf_counter()
        res = _run(args, f"deadbeat_{mode}", task, table, cfg, f"deadbeat ({mode})", ex)
        summary["deadbeat_seconds"][mode] = time.perf_counter() - t0
        np.savez_compressed(out_dir(args) / f"deadbeat_{mode}.npz", **table, **res)
        summary["tables"][mode] = cp.deadbeat_summary(table, res)
        summary["failure_codes"][mode] = _codes(table, res["failure"])
    np.savez_compressed(out_dir(args) / "fig14.npz", **cp.fig14_paths(s["k"], s["c"]))
    return summary


def run_doa(args) -> int:
    s = settings(args)
    gait = tuple(float(v) for v in args.gait)
    z, yd = cp.ic_grid(*s["grid"])
    summary = {"settings": s, "gait_apex": gait, "models": {}}
    t0 = time.perf_counter()
    with executor(args) as ex:
        for name in cp.MODELS:
            try:
                g = cp.gait_at(name, gait, s["k"], s["c"])
            except ValueError as exc:
                summary["models"][name] = {"error": str(exc)}
                continue
            cfg = {"stage": "doa", "model": name, "gait": g, "strides": s["strides"],
                   "grid": s["grid"]}
            task = partial(cp.doa_task, model_name=name, gait=g, k=s["k"], c=s["c"],
                           n_strides=s["strides"])
            res = _run(args, f"doa_{name}", task, {"z0": z, "ydot0": yd}, cfg,
                       f"DoA {name}", ex)
            np.savez_compressed(out_dir(args) / f"doa_{name}.npz", z0=z, ydot0=yd, **res)
            summary["models"][name] = {"gait": g,
                                       "converged": 100.0 * float(np.mean(res["converged"])),
                                       "survived": 100.0 * float(np.mean(res["survived"]))}
    summary["seconds"] = time.perf_counter() - t0
    _save(out_dir(args) / "doa.json", summary)
    for name, v in summary["models"].items():
        print(f"{name:8s} " + (v.get("error") or
                               f"converged {v['converged']:.1f}%  survived {v['survived']:.1f}%"))
    return 0


def run_energy(args) -> int:
    s = settings(args)
    t0 = time.perf_counter()
    with executor(args) as ex:
        g = gaits(args, s, ex)
        parts = [{"model": np.full(len(v["z0"]), m), **{key: v[key] for key in
                  ("z0", "ydot0") + cp.CONTROL_NAMES}} for m, v in enumerate(g.values())]
        table = {key: np.concatenate([p[key] for p in parts]) for key in parts[0]}
        cfg = {"stage": "energy", "k": s["k"], "c": s["c"], "grid": s["grid"]}
        res = _run(args, "energy", partial(cp.energy_task, k=s["k"], c=s["c"]), table, cfg,
                   "energy", ex)
    np.savez_compressed(out_dir(args) / "energy.npz", **table, **res)
    summary = {"settings": s, "seconds": time.perf_counter() - t0, "models": {}}
    for m, name in enumerate(cp.MODELS):
        sel = (table["model"] == m) & np.isfinite(res["cot"])
        summary["models"][name] = {
            "gaits": int(sel.sum()),
            "balance_max": float(np.max(np.abs(res["balance"][sel]), initial=0.0)),
            **{key: _stats(res[key][sel]) for key in ("leg", "hip", "damping", "positive",
                                                      "stride", "cot")}}
    _save(out_dir(args) / "energy.json", summary)
    for name, v in summary["models"].items():
        print(f"{name:8s} gaits {v['gaits']:5d}  CoT median {v['cot']['median']:.4f}  "
              f"positive work/stride median {v['positive']['median']:.4f}")
    return 0


def _stats(v) -> dict:
    if v.size == 0:
        return {"mean": float("nan"), "median": float("nan"), "p10": float("nan"),
                "p90": float("nan")}
    return {"mean": float(np.mean(v)), "median": float(np.median(v)),
            "p10": float(np.percentile(v, 10)), "p90": float(np.percentile(v, 90))}


def _print_tables(summary, table: int) -> None:
    if table == 7:
        for mode, tab in summary["tables"].items():
            print(f"Table 7 ({mode} planner): P_a mean +- std [%] (clean runs), "
                  "(failed %, unconverged-plan %)")
            for name, row in tab.items():
                cells = "  ".join(f"T{t}: {c['P_a'][0]:.3g}+-{c['P_a'][1]:.3g} "
                                  f"({c['failed']:.0f}, {c.get('unconverged', 0):.0f})"
                                  for t, c in row.items())
                print(f"  {name:8s} {cells}")
        return
    tab = summary["tables"][str(table)]
    print(f"Table {table} [%]")
    for name, row in tab.items():
        print(f"  {name:8s} " + "  ".join(f"T{t}: {v:6.2f}" for t, v in row.items()))


def run_report(args) -> int:
    from mdslip_core.cli.report import write_report
    out = args.out
    if out is None:
        out = "out/reproduction"
        if not Path(out, "open_loop.json").exists() and \
                Path("out/reproduction-quick", "open_loop.json").exists():
            out = "out/reproduction-quick"
    if not Path(out).is_dir():
        raise ValueError(f"--out {out}: no such results folder; run `mdslip campaign` first")
    path = write_report(Path(out), Path(args.doc), Path(args.figures))
    print(f"wrote {path}")
    return 0
