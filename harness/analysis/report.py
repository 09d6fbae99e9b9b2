"""The validation report: ``report.md``, a self-contained ``report.html`` (figures embedded) and
``figures/*.png``, from the validation summary and the run records it names (a sink: it reads the
records, never the world or a backend)."""

from __future__ import annotations

import base64
import html
from pathlib import Path

import numpy as np

from harness.airframe.model import coordinated_roll_deg
from harness.analysis.metrics import SUCCESS_KS
from harness.analysis.validate import PARITY_POINTS, read_episodes
from harness.world.rules import FAILURE_CAUSES


def _figures(summary: dict, out: Path) -> dict[str, Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas as pd

    folder = out / "figures"
    folder.mkdir(parents=True, exist_ok=True)
    written = {}
    scenarios = summary["scenarios"]

    fig, axes = plt.subplots(1, len(SUCCESS_KS), figsize=(4 * len(SUCCESS_KS), 3.2), sharey=True)
    x = np.arange(len(scenarios))
    for ax, k in zip(axes, SUCCESS_KS):
        shown = [b for b in ("pointmass", "continuous", "ideal", "reduced", "jsbsim")
                 if all(b in s["backends"] for s in scenarios)]
        colors = {"pointmass": "tab:blue", "continuous": "tab:cyan", "ideal": "tab:green", "reduced": "tab:purple",
                  "jsbsim": "tab:red"}
        width = 0.8 / len(shown)
        for j, backend in enumerate(shown):
            rates = [s["backends"][backend][f"success@{k}"] for s in scenarios]
            mid = np.array([r["rate"] for r in rates]) * 100
            err = np.array([[r["rate"] - r["ci_low"], r["ci_high"] - r["rate"]] for r in rates]).T * 100
            offset = (j - (len(shown) - 1) / 2) * width
            ax.bar(x + offset, mid, width, yerr=err, color=colors[backend], label=backend, capsize=3)
        ax.set_xticks(x, [s["scenario"] for s in scenarios])
        ax.set_title(f"success@{k} (Wilson 95 %)")
        ax.set_ylim(0, 105)
    axes[0].set_ylabel("%")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    written["success"] = folder / "success.png"
    fig.savefig(written["success"], dpi=100)
    plt.close(fig)

    causes = list(scenarios[0]["backends"]["pointmass"]["failure_causes"])
    fig, ax = plt.subplots(figsize=(max(4, 1.6 * len(scenarios) * 2), 3.2))
    labels, bottoms = [], np.zeros(2 * len(scenarios))
    for s in scenarios:
        labels += [f"{s['scenario']}\npoint mass", f"{s['scenario']}\nJSBSim"]
    for cause in causes:
        values = np.array(
            [s["backends"][b]["failure_causes"][cause] for s in scenarios for b in ("pointmass", "jsbsim")]
        )
        ax.bar(np.arange(len(labels)), values, bottom=bottoms, label=cause)
        bottoms += values
    ax.set_xticks(np.arange(len(labels)), labels, fontsize=8)
    ax.set_ylabel("episodes")
    ax.set_title("failure causes (at the scenario's K)")
    ax.legend(fontsize=7, ncol=3)
    fig.tight_layout()
    written["failures"] = folder / "failures.png"
    fig.savefig(written["failures"], dpi=100)
    plt.close(fig)

    frames = [pd.read_parquet(out / s["scenario"] / "jsbsim" / "steps.parquet") for s in scenarios]
    rows = pd.concat(frames)
    rows = rows[(rows["vehicle"] != "target") & rows["ay_cmd"].notna()]
    fig, axes = plt.subplots(1, 3, figsize=(13.5, 3.8))
    limit = float(np.nanmax(np.abs(rows["ay_cmd"]))) * 1.3
    axes[0].hist2d(rows["ay_cmd"], rows["ay_achieved"].fillna(0.0), bins=41, range=[[-limit, limit]] * 2, cmap="Blues")
    axes[0].plot([-limit, limit], [-limit, limit], color="k", lw=0.6)
    axes[0].set_xlabel("a_y commanded (m/s^2)")
    axes[0].set_ylabel("a_y achieved, step mean (m/s^2)")
    axes[0].set_title("JSBSim: the path's a_y against the command")
    ay = np.linspace(-limit, limit, 121)
    axes[1].scatter(rows["ay_achieved"], rows["bank_deg"], s=2, alpha=0.3, label="JSBSim steps")
    axes[1].plot(ay, coordinated_roll_deg(ay), color="k", lw=0.8, label="-atan(a_y / g)")
    axes[1].set_xlabel("a_y achieved (m/s^2, positive left)")
    axes[1].set_ylabel("bank (deg, positive right)")
    axes[1].set_title("bank against the coordinated-turn curve")
    axes[1].legend(fontsize=7)
    bank = np.linspace(-60, 60, 121)
    axes[2].scatter(rows["bank_deg"], rows["load_factor"], s=2, alpha=0.3, label="JSBSim steps")
    axes[2].plot(bank, 1 / np.cos(np.radians(bank)), color="k", lw=0.8, label="1 / cos(bank)")
    axes[2].set_xlabel("bank (deg)")
    axes[2].set_ylabel("load factor")
    axes[2].set_title("load factor against the coordinated-turn curve")
    axes[2].legend(fontsize=7)
    fig.tight_layout()
    written["tracking"] = folder / "tracking.png"
    fig.savefig(written["tracking"], dpi=100)
    plt.close(fig)
    for entry in scenarios:
        written[f"arena_{entry['scenario']}"] = _arena_plot(entry, out, folder / f"arena_{entry['scenario']}.png")
    if all("budget" in entry for entry in scenarios):
        written["budget"] = _budget_plot(scenarios, folder / "budget.png")
    if summary.get("turn_sweep_steps"):
        fig, ax = plt.subplots(figsize=(6, 3.4))
        for step in summary["turn_sweep_steps"]:
            ax.plot(
                step["t"], np.array(step["ay_flown"]) / step["ay"], label=f"{step['speed']:g} m/s, {step['ay']:g} m/s^2"
            )
        ax.axhline(1.0, color="k", lw=0.6)
        ax.set_xlabel("s")
        ax.set_ylabel("a_y / a_y commanded")
        ax.set_title("JSBSim: the path's a_y after a step (point mass: 1 at once)", fontsize=10)
        ax.legend(fontsize=7)
        fig.tight_layout()
        written["turn_steps"] = folder / "turn_steps.png"
        fig.savefig(written["turn_steps"], dpi=100)
        plt.close(fig)
    for k, result in enumerate(summary.get("sweeps", [])):
        from harness.analysis.sweep import plot_sweep

        written[f"sweep_{k}"] = plot_sweep(result, folder / f"sweep_{k}.png")
    for entry in scenarios:
        if "open_loop" in entry:
            from harness.analysis.replay import plot_replay

            written[f"open_loop_{entry['scenario']}"] = plot_replay(
                entry["open_loop"], folder / f"open_loop_{entry['scenario']}.png"
            )
    return written


def _picked_episodes(out: Path, scenario: str, count: int = 4) -> list[tuple[int, str]]:
    """Up to ``count`` episodes of a scenario, discordant ones first (JSBSim only, point mass only),
    then one success on both and one failure on both: (episode, cell)."""
    outcome = {backend: {e["episode"]: e["success@10"]
                         for e in read_episodes(out / scenario / backend)}
               for backend in ("pointmass", "jsbsim")}
    cells = {"JSBSim only": [], "point mass only": [], "both": [], "neither": []}
    for episode, pm in outcome["pointmass"].items():
        js = outcome["jsbsim"][episode]
        cells["both" if pm and js else "point mass only" if pm else "JSBSim only" if js else "neither"].append(episode)
    picked: list[tuple[int, str]] = []
    for cell in ("point mass only", "JSBSim only", "both", "neither"):
        take = cells[cell][: (2 if cell in ("point mass only", "JSBSim only") else 1)]
        picked += [(e, cell) for e in take]
    return picked[:count]


def _arena_plot(entry: dict, out: Path, path: Path) -> Path:
    """A few episodes of one scenario, both backends' paths over the arena, its obstacles and the
    target's capture circle at its final position (from the run records)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from harness.sinks.record import read_record

    scenario = entry["scenario"]
    records = {b: read_record(out / scenario / b / "steps.parquet") for b in ("pointmass", "jsbsim")}
    frames = {b: table.to_pandas() for b, (table, _) in records.items()}
    metadata = records["pointmass"][1]
    picked = _picked_episodes(out, scenario)
    fig, axes = plt.subplots(1, max(len(picked), 1), figsize=(3.4 * max(len(picked), 1), 3.6), squeeze=False)
    width, height = metadata.get("arena", [1000.0, 1000.0])
    for ax, (episode, cell) in zip(axes[0], picked):
        for x, y, radius in metadata.get("obstacles", {}).get(str(episode), []):
            ax.add_patch(plt.Circle((x, y), radius, color="grey", alpha=0.5))
        for backend, style in (("pointmass", "-"), ("jsbsim", "--")):
            rows = frames[backend][frames[backend]["episode"] == episode]
            for vehicle, color in (
                ("uav_0", "tab:blue"),
                ("uav_1", "tab:orange"),
                ("uav_2", "tab:green"),
                ("target", "tab:red"),
            ):
                track = rows[rows["vehicle"] == vehicle].sort_values("step")
                ax.plot(track["x"], track["y"], style, color=color, lw=0.9)
            last = rows[rows["vehicle"] == "target"].sort_values("step").iloc[-1]
            ax.add_patch(
                plt.Circle(
                    (last["x"], last["y"]),
                    metadata.get("capture_radius", 100.0),
                    fill=False,
                    ls=style,
                    color="tab:red",
                    lw=0.6,
                )
            )
        ax.set_xlim(0, width)
        ax.set_ylim(0, height)
        ax.set_aspect("equal")
        ax.set_title(f"episode {episode}: {cell}", fontsize=9)
        ax.tick_params(labelsize=7)
    fig.suptitle(
        f"{scenario}: point mass (solid) and JSBSim (dashed); UAVs blue, orange, green, target red", fontsize=9
    )
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


BUDGET_LABELS = {"pointmass": "point mass", "continuous": "continuous time", "ideal": "ideal aircraft",
                 "reduced": "reduced-order", "jsbsim": "JSBSim"}


def _budget_plot(scenarios: list[dict], path: Path, k: int = 10) -> Path:
    """The loss budget as a waterfall per scenario: the point mass's success@k, each step of the chain
    as a floating bar of its paired difference (whisker: its 95 % interval), and JSBSim's at the end."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(scenarios), figsize=(3.6 * len(scenarios), 3.6), sharey=True, squeeze=False)
    key = f"success@{k}"
    for ax, entry in zip(axes[0], scenarios):
        budget = entry["budget"]
        chain = budget["chain"]
        start = entry["backends"][chain[0]][key]["rate"] * 100
        level = start
        ax.bar(0, start, color="tab:blue")
        for j, step in enumerate(budget["steps"], start=1):
            p = step[key]
            d = p["difference"] * 100
            ax.bar(j, d, bottom=level, color="tab:green" if d >= 0 else "tab:red")
            if p["ci_low"] is not None:
                ax.errorbar(j, level + d, yerr=[[d - p["ci_low"] * 100], [p["ci_high"] * 100 - d]], color="k",
                            capsize=3, lw=0.8)
            level += d
        end = len(chain)
        ax.bar(end, level, color="tab:blue")
        ax.set_xticks(range(end + 1), [BUDGET_LABELS.get(chain[0], chain[0])]
                      + [f"-> {BUDGET_LABELS.get(st['to'], st['to'])}" for st in budget["steps"]]
                      + [BUDGET_LABELS.get(chain[-1], chain[-1])], rotation=40, ha="right", fontsize=7)
        low = min(start, level) - 15
        ax.set_ylim(max(0.0, low), 100)
        ax.set_title(f"{entry['scenario']}: {key}", fontsize=9)
    axes[0, 0].set_ylabel("% (paired steps, 95 % whiskers)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def budget_markdown(summary: dict, figures: dict[str, Path]) -> list[str]:
    """The loss budget section: per scenario and k, each step's paired difference and interval."""
    if not all("budget" in s for s in summary["scenarios"]):
        return []
    from harness.analysis.validate import BUDGET_STEPS

    lines = ["## Loss budget", "",
             "The same episodes flown by each backend of the chain, from the paper's point mass to JSBSim; each "
             "step's paired difference (points of success, Newcombe 95 %) is what that step of realism costs "
             "(docs/validation.md, \"The loss budget\"). The steps add up to the total.", ""]
    chain_steps = {}
    rows = []
    for s in summary["scenarios"]:
        for k in SUCCESS_KS:
            key = f"success@{k}"
            cells = [s["scenario"], f"@{k}", _rate_cell(s["backends"][s["budget"]["chain"][0]][key])]
            for step in s["budget"]["steps"]:
                chain_steps[(step["from"], step["to"])] = step["meaning"]
                cells.append(paired_cell(step[key]))
            cells += [paired_cell(s["budget"]["total"][key]),
                      _rate_cell(s["backends"][s["budget"]["chain"][-1]][key])]
            rows.append(cells)
    first = summary["scenarios"][0]["budget"]
    header = ["scenario", "k", BUDGET_LABELS.get(first["chain"][0], first["chain"][0]) + " %"]
    header += [f"-> {BUDGET_LABELS.get(st['to'], st['to'])}" for st in first["steps"]]
    header += ["total", BUDGET_LABELS.get(first["chain"][-1], first["chain"][-1]) + " %"]
    lines += _md_table(header, rows) + [""]
    lines += [f"- **{BUDGET_LABELS.get(a, a)} -> {BUDGET_LABELS.get(b, b)}**: {BUDGET_STEPS.get((a, b), m)}"
              for (a, b), m in chain_steps.items()]
    if "budget" in figures:
        lines += ["", f"![budget]({figures['budget'].relative_to(figures['budget'].parents[1])})"]
    return lines + [""]


def paired_cell(p: dict) -> str:
    """A paired difference with its interval, in points (no interval for copies of one episode)."""
    if p["ci_low"] is None:
        return f"{p['difference'] * 100:+.1f} (deterministic)"
    return f"{p['difference'] * 100:+.1f} [{p['ci_low'] * 100:+.1f}, {p['ci_high'] * 100:+.1f}]"


def _md_table(header: list[str], rows: list[list]) -> list[str]:
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + [
        "| " + " | ".join(str(c) for c in row) + " |" for row in rows
    ]


def _or_dash(value, spec: str) -> str:
    """A figure of the envelope, or a dash where the airframe has none (strict JSON's null)."""
    return "-" if value is None else format(value, spec)


def report_markdown(summary: dict, figures: dict[str, Path]) -> str:
    lines = [
        f"# Sim-to-sim validation: {summary['policy']}",
        "",
        f"{summary['episodes']} episodes per scenario (seeds from "
        + ", ".join(f"{s['seed']} for {s['scenario']}" for s in summary["scenarios"])
        + "), the same initial states on the point mass and on JSBSim aircraft behind their autopilot.",
        "",
        "## Success",
        "",
    ]
    rows = []
    for s in summary["scenarios"]:
        for k in SUCCESS_KS:
            p, key = s["paired"][f"success@{k}"], f"success@{k}"
            pm, js = s["backends"]["pointmass"][key], s["backends"]["jsbsim"][key]
            red = s["backends"].get("reduced", {}).get(key)
            rows.append(
                [
                    s["scenario"],
                    f"@{k}",
                    _rate_cell(pm),
                    _rate_cell(js),
                    paired_cell(p),
                    f"{p['both']} / {p['a_only']} / {p['b_only']} / {p['neither']}",
                    "-" if p["mcnemar_p"] is None else f"{p['mcnemar_p']:.3g}",
                    p["parity"] or "deterministic",
                    "-" if red is None else _rate_cell(red),
                    "-" if "paired_reduced" not in s else paired_cell(s["paired_reduced"][key]),
                ]
            )
    lines += _md_table(
        [
            "scenario",
            "k",
            "point mass % [95 %]",
            "JSBSim % [95 %]",
            "JSBSim - point mass (paired 95 %)",
            "both / pm only / JSBSim only / neither",
            "McNemar p",
            f"parity (+-{PARITY_POINTS:g} points)",
            "reduced-order % [95 %]",
            "JSBSim - reduced (paired 95 %)",
        ],
        rows,
    )
    lines += ["", "Parity holds only where the paired 95 % interval lies inside the margin, fails where it lies "
              "wholly outside, and is inconclusive otherwise; a scenario whose episodes are copies of one "
              "(distinct episodes: " + ", ".join(f"{s['scenario']} {s['backends']['pointmass']['distinct_episodes']}"
                                                  for s in summary["scenarios"]) + ") gets no interval.", ""]
    lines += ["### Failure causes", ""]
    causes = FAILURE_CAUSES
    lines += _md_table(
        ["scenario", "backend", "episodes", *causes],
        [[s["scenario"], backend, b["episodes"], *(b["failure_causes"].get(c, 0) for c in causes)]
         for s in summary["scenarios"] for backend, b in s["backends"].items()],
    )
    lines += [
        "",
        f"![success]({figures['success'].relative_to(figures['success'].parents[1])})",
        "",
        f"![failures]({figures['failures'].relative_to(figures['failures'].parents[1])})",
        "",
    ]
    lines += budget_markdown(summary, figures)
    styled = [[s["scenario"], backend, *_style_cells(style)] for s in summary["scenarios"]
              for backend, style in s.get("style", {}).items()]
    if styled:
        lines += ["### How it flies", ""] + _md_table(["scenario", "backend", *STYLE_HEADER], styled) + [""]
    lines += [
        "## Tracking (JSBSim)",
        "",
    ]
    rows = []
    for s in summary["scenarios"]:
        t = s["tracking"]
        rows.append(
            [
                s["scenario"],
                f"{t['ay']['rms_error']:.2f} / {t['ay']['bias']:+.2f} / {t['ay']['best_lag_steps']}",
                f"{t['ax']['rms_error']:.2f} / {t['ax']['bias']:+.2f} / {t['ax']['best_lag_steps']}",
                _fmt(t["bank"]["steady_median_abs_error_deg"], 2),
                _fmt(t["load_factor"]["steady_median_abs_error"], 3),
                f"{t['stall_margin_deg']['min']:.2f} / {t['stall_margin_deg']['p5']:.2f}",
                f"{t['saturated_fraction'] * 100:.1f} %",
                f"{t['ay_at_limit_fraction'] * 100:.1f} %",
                f"{t['ay_reversal_fraction'] * 100:.1f} %",
            ]
        )
    lines += _md_table(
        [
            "scenario",
            "a_y RMS / bias / lag (steps)",
            "a_x RMS / bias / lag",
            "bank error, steady (deg)",
            "n error, steady",
            "stall margin min / p5 (deg)",
            "saturated",
            "a_y at limit",
            "a_y reversals",
        ],
        rows,
    )
    tracked = [s for s in summary["scenarios"] if "ay_tracking" in s]
    if tracked:
        backends = list(tracked[0]["ay_tracking"])
        lines += ["", "The step-mean a_y against its command on every backend, the same episodes (RMS m/s^2 / "
                  "best lag in steps: the point mass follows at once, the ideal aircraft at its roll authority):",
                  ""]
        lines += _md_table(["scenario", *(BUDGET_LABELS.get(b, b) for b in backends)],
                           [[s["scenario"], *(f"{s['ay_tracking'][b]['rms_error']:.2f} / "
                                              f"{s['ay_tracking'][b]['best_lag_steps']}" if b in s["ay_tracking"]
                                              else "-" for b in backends)] for s in tracked])
    lines += [
        "",
        f"![tracking]({figures['tracking'].relative_to(figures['tracking'].parents[1])})",
        "",
        "Episodes of each paired cell (discordant ones first), both backends' paths:",
        "",
    ]
    for s in summary["scenarios"]:
        key = f"arena_{s['scenario']}"
        lines += [f"![{key}]({figures[key].relative_to(figures[key].parents[1])})", ""]
    if any("open_loop" in s for s in summary["scenarios"]):
        lines += [
            "## Open loop: the point mass's commands flown by the aircraft",
            "",
            "Each recorded point-mass episode's commands flown through JSBSim from the same initial state, no "
            "policy in the loop: how far the aircraft's path departs from the point mass's (all UAVs).",
            "",
        ]
        rows = []
        for s in summary["scenarios"]:
            o = s["open_loop"]
            at = {t: k for k, t in enumerate(o["time_s"])}
            pick = [at.get(t) for t in (1.0, 2.0, 5.0)]
            cells = [
                f"{o['position_divergence_m']['median'][k]:.1f} / {o['position_divergence_m']['p90'][k]:.1f}"
                if k is not None
                else "-"
                for k in pick
            ]
            exceeds = o["median_exceeds"]
            rows.append([s["scenario"], *cells, _when(exceeds["safe_radius_s"]), _when(exceeds["capture_radius_s"])])
        lines += _md_table(
            [
                "scenario",
                "divergence at 1 s, median / p90 (m)",
                "at 2 s",
                "at 5 s",
                "median exceeds r_safe",
                "median exceeds r_cap",
            ],
            rows,
        )
        lines.append("")
        for s in summary["scenarios"]:
            key = f"open_loop_{s['scenario']}"
            if key in figures:
                lines += [f"![{key}]({figures[key].relative_to(figures[key].parents[1])})", ""]
    if summary.get("turn_sweep"):
        lines += ["## Turn sweep (JSBSim, steady turns)", ""]
        lines += _md_table(
            ["V (m/s)", "a_y", "radius / V^2/a_y (m)", "bank / atan (deg)", "n / 1/cos", "T_eq (s)"],
            [
                [
                    f"{p['speed']:g}",
                    f"{p['ay']:g}",
                    f"{p['radius']:.1f} / {p['radius_theory']:.1f}",
                    f"{p['bank_deg']:.2f} / {p['bank_theory_deg']:.2f}",
                    f"{p['load_factor']:.3f} / {p['load_factor_theory']:.3f}",
                    f"{p['equivalent_lag_s']:.2f}",
                ]
                for p in summary["turn_sweep"]
            ],
        )
        if "turn_steps" in figures:
            lines += ["", f"![turn_steps]({figures['turn_steps'].relative_to(figures['turn_steps'].parents[1])})"]
        lines.append("")
    if summary.get("envelope"):
        lines += ["", "Turn envelope (largest steady level-turn bank that trims, `harness airframe envelope`):", ""]
        lines += _md_table(
            ["V (m/s)", "max bank (deg)", "load factor", "R_min (m)", "stall margin (deg)"],
            [
                [
                    f"{e['speed']:g}",
                    _or_dash(e["max_bank_deg"], "g"),
                    _or_dash(e["load_factor"], ".2f"),
                    _or_dash(e["radius_min"], ".1f"),  # null where no steady turn trims at that speed
                    _or_dash(e["stall_margin_deg"], ".1f"),
                ]
                for e in summary["envelope"]
            ],
        )
        lines.append("")
    for k, result in enumerate(summary.get("sweeps", [])):
        lines += [
            f"## Robustness: {result['key']} ({result['scenario']}, {result['backend']}, "
            f"{result['episodes']} episodes per value)",
            "",
        ]
        lines += _md_table(
            ["value", "success@1", "success@5", "success@10"],
            [
                [
                    row["value"],
                    *(_rate_cell(row[f"success@{j}"]) for j in SUCCESS_KS),
                ]
                for row in result["results"]
            ],
        )
        lines += ["", f"![sweep_{k}]({figures[f'sweep_{k}'].relative_to(figures[f'sweep_{k}'].parents[1])})", ""]
    if summary.get("paper_check"):
        from harness.analysis.paper_check import claims_markdown

        lines += ["## The paper's claims against its data", "", claims_markdown(summary["paper_check"]), ""]
    lines += ["## Verdicts", ""]
    lines += _md_table(
        ["check", "threshold", "measured", "verdict"],
        [
            [v["check"], v["threshold"], v["measured"],
             v.get("verdict") or {True: "holds", False: "**fails**", None: "-"}[v["holds"]]]
            for v in summary["verdicts"]
        ],
    )
    lines += [
        "",
        "Evidence: the success table and figures (parity), the tracking table and figure (coordinated "
        "turns, stall margin), the turn sweep (radii). Per-episode files: `<scenario>/<backend>/`.",
        "",
    ]
    return "\n".join(lines)


def _when(seconds) -> str:
    return "never" if seconds is None else f"after {seconds:g} s"


def _fmt(value, digits: int) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def report_html(markdown: str, figures: dict[str, Path]) -> str:
    """The Markdown as a self-contained page: tables as tables, figures embedded as data URIs."""
    body, table = [], []

    def flush() -> None:
        if table:
            rows = [r for r in table if not set(r.replace("|", "").strip()) <= {"-"}]
            cells = [[html.escape(c.strip()).replace("**", "") for c in r.strip().strip("|").split("|")] for r in rows]
            body.append(
                "<table><tr>"
                + "".join(f"<th>{c}</th>" for c in cells[0])
                + "</tr>"
                + "".join("<tr>" + "".join(f"<td>{c}</td>" for c in row) + "</tr>" for row in cells[1:])
                + "</table>"
            )
            table.clear()

    by_name = {p.name: p for p in figures.values()}
    for line in markdown.splitlines():
        if line.startswith("|"):
            table.append(line)
            continue
        flush()
        if line.startswith("# "):
            body.append(f"<h1>{html.escape(line[2:])}</h1>")
        elif line.startswith("## "):
            body.append(f"<h2>{html.escape(line[3:])}</h2>")
        elif line.startswith("!["):
            name = Path(line[line.index("(") + 1 : -1]).name
            data = base64.b64encode(by_name[name].read_bytes()).decode()
            body.append(f'<p><img alt="{html.escape(name)}" src="data:image/png;base64,{data}"></p>')
        elif line.strip():
            body.append(f"<p>{html.escape(line)}</p>")
    flush()
    style = (
        "body{font-family:sans-serif;max-width:1100px;margin:2em auto}table{border-collapse:collapse;"
        "font-size:13px}td,th{border:1px solid #ccc;padding:3px 6px}img{max-width:100%}"
    )
    return (
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>validation</title><style>{style}</style></head>"
        f"<body>{''.join(body)}</body></html>\n"
    )


def write_report(summary: dict, out: Path) -> dict[str, Path]:
    """Figures, report.md and report.html under ``out``."""
    from harness.atomic import write_text

    figures = _figures(summary, out)
    markdown = report_markdown(summary, figures)
    write_text(out / "report.md", markdown)
    write_text(out / "report.html", report_html(markdown, figures))
    return {"report_md": out / "report.md", "report_html": out / "report.html", **figures}


STYLE_HEADER = ["p95 a_y command (m/s^2)", "p95 bank needed (deg)", "hard reversals (%)",
                "obstacle clearance median / p10 (m)", "steps to success (median)"]


def _style_cells(style: dict) -> list[str]:
    """A flight_style's figures as table cells."""
    clearance = style["obstacle_clearance_m"]
    steps = style["steps_to_success"]["median"]
    return [f"{style['ay_command_p95']:.1f}", f"{style['bank_needed_p95_deg']:.1f}",
            f"{style['hard_reversal_fraction'] * 100:.2f}",
            "-" if clearance is None else f"{clearance['median']:.1f} / {clearance['p10']:.1f}",
            _or_dash(steps, "g")]


def _rate_cell(figure: dict) -> str:
    """A success rate with its Wilson interval, in %."""
    return f"{figure['rate'] * 100:.1f} [{figure['ci_low'] * 100:.1f}, {figure['ci_high'] * 100:.1f}]"


def _paired_with_p(p: dict) -> str:
    return f"{paired_cell(p)}, p " + ("-" if p["mcnemar_p"] is None else f"{p['mcnemar_p']:.3g}")


def comparison_markdown(summary: dict) -> str:
    """The side-by-side report of several policies' validations (``compare_policies``)."""
    policies = summary["policies"]
    lines = [f"# Side by side: {', '.join(policies)}", "",
             f"{summary['episodes']} episodes per scenario, policy and backend, the same initial states for every "
             f"policy and backend. Each policy's own report: "
             + ", ".join(f"[{p}]({p}/report.html)" for p in policies) + ".", ""]
    opponent = summary.get("opponent") or {}
    if opponent.get("target_policy"):
        lines += [f"Every policy's pursuers fly against one opponent: the learned target of "
                  f"`{opponent['name']}` ({opponent['target_policy']}), so that a difference between them is the "
                  "pursuers' (`--target-policy` chooses it).", ""]
    elif opponent:
        lines += [f"Targets: {opponent['kind']} (each policy against its own co-trained target where 'own': a "
                  "difference then mixes the pursuers with their targets).", ""]
    lines += ["## Success", ""]
    rows = []
    for scenario, by_policy in summary["success"].items():
        for policy, by_backend in by_policy.items():
            for backend, figures in by_backend.items():
                rows.append([scenario, policy, backend, *(_rate_cell(figures[f"success@{k}"]) for k in SUCCESS_KS)])
    lines += _md_table(["scenario", "policy", "backend", *(f"success@{k} (%)" for k in SUCCESS_KS)], rows)
    lines += ["", "## JSBSim minus point mass, per policy (paired; parity: the 95 % interval inside +-5 points)", ""]
    rows = []
    for scenario, by_policy in summary["parity"].items():
        for policy, paired in by_policy.items():
            rows.append([scenario, policy, *(f"{paired_cell(paired[f'success@{k}'])} "
                                             f"{paired[f'success@{k}']['parity'] or '-'}" for k in SUCCESS_KS)])
    lines += _md_table(["scenario", "policy", *(f"@{k}" for k in SUCCESS_KS)], rows)
    lines += ["", f"## Each policy minus {policies[0]}, on the same episodes (paired, points; McNemar p)", ""]
    rows = []
    for scenario, comparisons in summary["comparison"].items():
        for row in comparisons:
            for backend in (b for b in ("jsbsim", "reduced", "ideal", "continuous", "pointmass") if b in row):
                paired = row[backend]
                rows.append([scenario, f"{row['b']} - {row['a']}", backend,
                             *(_paired_with_p(paired[f"success@{k}"]) for k in SUCCESS_KS)])
    lines += _md_table(["scenario", "difference", "backend", *(f"@{k}" for k in SUCCESS_KS)], rows)
    if summary.get("budget"):
        lines += ["", "## Loss budget, per policy (success@10, paired points [95 %] on the same episodes)", ""]
        rows, header = [], None
        for scenario, by_policy in summary["budget"].items():
            for policy, budget in by_policy.items():
                header = header or [f"-> {BUDGET_LABELS.get(st['to'], st['to'])}" for st in budget["steps"]]
                rows.append([scenario, policy, *(paired_cell(st["success@10"]) for st in budget["steps"]),
                             paired_cell(budget["total"]["success@10"])])
        lines += _md_table(["scenario", "policy", *(header or []), "total"], rows)
    lines += ["", "## How they fly", ""]
    lines += _md_table(["scenario", "policy", "backend", *STYLE_HEADER],
                       [[scenario, policy, backend, *_style_cells(style)]
                        for scenario, by_policy in summary.get("style", {}).items()
                        for policy, by_backend in by_policy.items() for backend, style in by_backend.items()])
    for result in summary.get("sweeps", []):
        lines += ["", f"## Robustness: {result['key']} ({result['scenario']}, {result['backend']}, "
                      f"{result['episodes']} episodes per value; success@10, %)", ""]
        lines += _md_table(["value", *policies], [
            [value, *(_rate_cell(result["policies"][p][i]["success@10"]) for p in policies)]
            for i, value in enumerate(result["values"])])
    lines.append("")
    return "\n".join(lines)


def write_comparison_report(summary: dict, out: Path) -> dict[str, Path]:
    """report.md and report.html of a side-by-side validation under ``out``."""
    from harness.atomic import write_text

    markdown = comparison_markdown(summary)
    write_text(out / "report.md", markdown)
    write_text(out / "report.html", report_html(markdown, {}))
    return {"report_md": out / "report.md", "report_html": out / "report.html"}
