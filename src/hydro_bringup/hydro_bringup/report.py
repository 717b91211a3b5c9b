"""``hydro report BAG --out DIR`` — results table and plots of a recorded plant run."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from hydro_common.layout import HYDRAULICS

from .timeline import read_run


def report(bag: Path, out: Path) -> str:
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
    from hydro_common.plotting import pyplot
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
    text = "\n".join(rows)
    (out / "run.md").write_text(text + "\n")
    files.append(out / "run.md")
    return text + "\n\nwrote " + ", ".join(str(f) for f in files)


def cmd_report(args) -> int:
    try:
        print(report(Path(args.bag), Path(args.out)))
    except Exception as exc:     # unreadable bag or missing topics: a message, not a traceback
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0
