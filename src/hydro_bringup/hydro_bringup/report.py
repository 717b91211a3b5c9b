"""``hydro report BAG --out DIR`` — results table and plots of a recorded plant run."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from hydro_common.layout import HYDRAULICS
from hydro_common.plotting import pyplot

from .timeline import read_run


#: what ``hydro report --signals`` can plot and ``--csv`` exports: name → (what, unit, scale)
SIGNALS = {
    "q": ("joint position (joint_states)", "rad or m", 1.0),
    "q_d": ("desired joint position (desired_joint_states)", "rad or m", 1.0),
    "error": ("tracking error q − q_d", "mrad or mm", 1e3),
    "q_true": ("true joint position (ground_truth/joint_states)", "rad or m", 1.0),
    "qd": ("joint velocity (joint_states; NaN: not measured)", "rad/s or m/s", 1.0),
    "effort": ("actuator effort at the joint", "N·m or N", 1.0),
    "p_a": ("chamber A pressure", "bar", 1e-5),
    "p_b": ("chamber B pressure", "bar", 1e-5),
    "spool": ("spool position", "—", 1.0),
    "length": ("actuator length (cylinder) or angle (motor)", "m or rad", 1.0),
    "velocity": ("actuator velocity (NaN: not measured)", "m/s or rad/s", 1.0),
    "volts": ("valve command (valve_command)", "V", 1.0),
}
DEFAULT_SIGNALS = ("q", "p_a")


def signals(run) -> dict:
    """Every signal of a run on one time axis, the joint_states' times: name → (t, values (n, k),
    column labels); a sample another topic lacks at that time is NaN."""
    names = run.names or []
    t = np.array([j[0] for j in run.joints])
    keys = [round(tk * 1e6) for tk in t]
    out = {"q": np.array([j[1] for j in run.joints]), "qd": np.array([j[2] for j in run.joints]),
           "effort": np.array([j[3] for j in run.joints])}

    def by_key(table, width):
        return np.array([table.get(k, np.full(width, np.nan)) for k in keys])
    nq = out["q"].shape[1] if out["q"].size else 0
    if run.desired:
        out["q_d"] = by_key(run.desired, nq)
        out["error"] = out["q"] - out["q_d"]
    if run.truth_joints:
        out["q_true"] = by_key({round(j[0] * 1e6): j[1] for j in run.truth_joints}, nq)
    if run.hyd:
        hyd = {round(h[0] * 1e6): h[1] for h in run.hyd}
        n_act = run.hyd[0][1].shape[1]
        for i, row in enumerate(HYDRAULICS.row_names):
            out[row] = by_key({k: v[i] for k, v in hyd.items()}, n_act)
    if run.cmd:
        out["volts"] = by_key(run.cmd, len(next(iter(run.cmd.values()))))
    labels = {name: names if name in ("q", "q_d", "error", "q_true", "qd", "effort") else
              [f"actuator {i + 1}" for i in range(values.shape[1])] for name, values in out.items()}
    return {name: (t, values, labels[name]) for name, values in out.items()}


def export_csv(run, path: Path) -> Path:
    """All signals of a run as one CSV: t, then <signal>_<column> in SI units (Pa, not bar)."""
    sig = signals(run)
    t = next(iter(sig.values()))[0]
    header, cols = ["t"], [t[:, None]]
    for name, (_, values, labels) in sig.items():
        header += [f"{name}_{label}".replace(" ", "") for label in labels]
        cols.append(values)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savetxt(path, np.hstack(cols), delimiter=",", header=",".join(header), comments="", fmt="%.9g")
    return path


def plot_signals(run, chosen, png: Path) -> Path:
    """One panel per chosen signal, units on the axis, a legend of its columns."""
    sig = signals(run)
    unknown = [c for c in chosen if c not in SIGNALS]
    if unknown:
        raise ValueError(f"unknown signal {unknown[0]!r} (one of {', '.join(SIGNALS)})")
    missing = [c for c in chosen if c not in sig]
    if missing:
        raise ValueError(f"the bag has no {missing[0]!r} (it has {', '.join(sig)})")
    plt = pyplot()
    fig, axes = plt.subplots(len(chosen), 1, figsize=(9, 2.6 * len(chosen) + 0.6), sharex=True, squeeze=False)
    for ax, name in zip(axes[:, 0], chosen):
        t, values, labels = sig[name]
        what, unit, scale = SIGNALS[name]
        for j, label in enumerate(labels):
            ax.plot(t, scale * values[:, j], lw=0.9, label=label)
        ax.set_ylabel(f"{name} ({unit})"), ax.set_title(what, fontsize=8), ax.grid(True)
        ax.legend(fontsize=7, loc="upper right", ncol=min(len(labels), 4))
    axes[-1, 0].set_xlabel("sim time (s)")
    fig.tight_layout()
    fig.savefig(png, dpi=100)
    plt.close(fig)
    return png


def report(bag: Path, out: Path, chosen=None, csv: Path | None = None) -> str:
    run = read_run(bag)
    names, joints, desired = run.names, run.joints, run.desired
    hyd = [(t, HYDRAULICS.rows_by_name(values)) for t, values in run.hyd]
    if not joints:
        raise ValueError(f"{bag}: no joint_states messages")
    t = np.array([j[0] for j in joints])
    q = np.array([j[1] for j in joints])
    qd = np.array([j[2] for j in joints])
    effort = np.array([j[3] for j in joints])
    rows = [f"{len(joints)} joint_states and {len(hyd)} hydraulics/state messages, sim time "
            f"{t[0]:.3f}–{t[-1]:.3f} s", "",
            "| joint | q start | q end | peak abs q̇ | peak abs effort |", "|---|---:|---:|---:|---:|"]
    for j, name in enumerate(names):
        rows.append(f"| {name} | {q[0, j]:.4f} | {q[-1, j]:.4f} | {np.abs(qd[:, j]).max():.4f} | "
                    f"{np.abs(effort[:, j]).max():.4g} |")
    files = []
    q_d = None
    if desired:            # tracking: the reference of each sample's time (desired_joint_states)
        keys = [round(tk * 1e6) for tk in t]
        have = np.array([k in desired for k in keys])
        if have.any():
            q_d = np.full_like(q, np.nan)
            q_d[have] = np.array([desired[k] for k, h in zip(keys, have) if h])
            err = (q - q_d)[have]
            rows += ["", f"tracking over {have.sum()} samples with a reference:", "",
                     "| joint | RMS error | max abs error |", "|---|---:|---:|"]
            for j, name in enumerate(names):
                rows.append(f"| {name} | {np.sqrt(np.mean(err[:, j] ** 2)):.3g} | {np.abs(err[:, j]).max():.3g} |")
    if hyd:
        th = np.array([h[0] for h in hyd])
        p_a, p_b, spool = (np.array([h[1][name] for h in hyd]) for name in ("p_a", "p_b", "spool"))
        rows += ["", "| actuator | peak p_A (bar) | peak p_B (bar) | min p (bar) | peak abs spool |",
                 "|---|---:|---:|---:|---:|"]
        for i in range(p_a.shape[1]):
            rows.append(f"| {i + 1} | {p_a[:, i].max() / 1e5:.1f} | {p_b[:, i].max() / 1e5:.1f} | "
                        f"{min(p_a[:, i].min(), p_b[:, i].min()) / 1e5:.2f} | {np.abs(spool[:, i]).max():.3f} |")
    out.mkdir(parents=True, exist_ok=True)
    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    for j, name in enumerate(names):
        line, = axes[0].plot(t, q[:, j], label=name)
        if q_d is not None:
            axes[0].plot(t, q_d[:, j], "--", color=line.get_color(), linewidth=0.8)
    axes[0].set_ylabel("q (rad or m)"), axes[0].legend(fontsize=7), axes[0].grid(True)
    if hyd:
        for i in range(p_a.shape[1]):
            axes[1].plot(th, p_a[:, i] / 1e5, label=f"p_A {i + 1}")
        axes[1].set_ylabel("p_A (bar)"), axes[1].legend(fontsize=7), axes[1].grid(True)
    axes[1].set_xlabel("sim time (s)")
    fig.tight_layout()
    png = out / "run.png"
    fig.savefig(png, dpi=100)
    plt.close(fig)
    files.append(png)
    if chosen:
        files.append(plot_signals(run, chosen, out / "signals.png"))
    if csv is not None:
        files.append(export_csv(run, csv))
    text = "\n".join(rows)
    (out / "run.md").write_text(text + "\n")
    files.append(out / "run.md")
    return text + "\n\nwrote " + ", ".join(str(f) for f in files)


def cmd_report(args) -> int:
    try:
        chosen = [c.strip() for c in args.signals.split(",") if c.strip()] if args.signals else None
        print(report(Path(args.bag), Path(args.out), chosen, Path(args.csv) if args.csv else None))
    except Exception as exc:     # unreadable bag or missing topics: a message, not a traceback
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0
