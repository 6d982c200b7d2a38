"""The report as Markdown (report.md): what differs from the paper first, then the Table, the
figures, the claims tested, the orderings, and every run with its card and command.

Pure text from the report dict of swaqjax.experiments.report (no I/O).
"""

from __future__ import annotations

from swaqjax.experiments import paper as P
from swaqjax.experiments.outcomes import format_duration

DASH = "–"
P_SIGNIFICANT = 0.05  # the level of "significant" in the text (report.P_SIGNIFICANT)


def _num(x: float | None, fmt: str) -> str:
    return DASH if x is None else format(x, fmt)


def interval(iv: dict, fmt: str) -> str:
    """"5.12 ± 0.31" (mean ± 95 % half-width), "5.12" for n = 1, "–" for n = 0."""
    if iv["mean"] is None:
        return DASH
    text = format(iv["mean"], fmt)
    return text if iv["ci_half"] is None else f"{text} ± {format(iv['ci_half'], fmt)}"


def _duration(iv: dict) -> str:
    if iv["mean"] is None:
        return DASH
    return format_duration(iv["mean"]) + ("" if iv["ci_half"] is None else f" ± {format_duration(iv['ci_half'])}")


def _params(train: int, infer: int) -> str:
    return f"{train:,}" if train == infer else f"{train:,} / {infer:,}"


def _short_device(name: str) -> str:
    return name.replace("NVIDIA ", "")


def _row(method: str, m: dict | None) -> str:
    paper = P.PAPER_TABLE.get(method)
    p_time = format_duration(paper.train_min * 60) if paper else DASH
    p_peak = f"{paper.peak_level:.4f}" if paper else DASH
    p_vx = f"{paper.vx_error:.4f}" if paper else DASH
    p_params = _params(paper.params_train, paper.params_infer) if paper else DASH
    p_macs = f"{paper.macs_m:.3f} M" if paper else DASH
    p_input = paper.input if paper else DASH
    if m is None:
        ours = ["0", DASH, DASH, DASH, DASH, DASH, DASH]
    else:
        o, c = m["outcomes"], m["complexity"]
        cards = ", ".join(_short_device(d) for d in m["devices"])
        ours = [str(m["n"]), f"{_duration(m['train_time_s'])} ({cards}; {', '.join(map(str, m['iterations']))} it.)",
                interval(o["peak_level"], ".3f"), interval(o["vx_error_last100"], ".3f"),
                _params(c["params_train"], c["params_deploy"]), f"{c['macs_deploy'] / 1e6:.3f} M", c["input"]]
    cells = [P.label(method), ours[0], ours[1], p_time, ours[2], p_peak, ours[3], p_vx, ours[4], p_params, ours[5],
             p_macs, ours[6], p_input]
    return "| " + " | ".join(cells) + " |"


def table(report: dict) -> list[str]:
    """The paper's Table, ours beside the paper's (the five systems, then the ablations run)."""
    methods = report["methods"]
    head = ("| policy | n | training time (card; iterations) | paper | peak mean terrain level | paper | "
            "mean v_x error, last 100 it. [m/s] | paper | actor params train / infer | paper | "
            "inference MACs / step | paper | input | paper |")
    lines = [head, "|" + "---|" * 14]
    lines += [_row(m, methods.get(m)) for m in P.SYSTEMS]
    ablations = [m for m in P.ABLATIONS if m in methods]
    if ablations:
        lines.append("| *ablations of SWAQ* |" + " |" * 13)
        lines += [_row(m, methods[m]) for m in ablations]
    return lines


def _welch_text(w: dict, fmt: str = ".3g") -> str:
    if w["diff"] is None:
        return DASH
    text = format(w["diff"], "+" + fmt)
    if w["lo"] is not None and w["p"] is not None:
        text += f" [{format(w['lo'], fmt)}, {format(w['hi'], fmt)}]"
    return text


def _p(w: dict) -> str:
    return DASH if w["p"] is None else f"{w['p']:.2g}"


def _significant(w: dict) -> bool:
    return w["p"] is not None and w["p"] < P_SIGNIFICANT


def _not_significant(w: dict) -> str:
    return ("not significant" if w["p"] is not None else
            "no test: " + (w["why"] or "too few seeds"))


def differences(report: dict) -> list[str]:
    """Plain statements of where our runs disagree with the paper (or cannot be compared yet):
    each reversed claim; each pair of the Table's columns in another order (significant ones one
    by one, the others in one line); SWAQ over DWAQ as the abstract puts it; what is missing."""
    out = []
    methods = report["methods"]
    claimed = set()
    for c in report["claims"]:
        w = c["welch"]
        claimed.add((c["outcome"], c["a"], c["b"]))
        if c["verdict"].startswith("reversed"):
            name = P.OUTCOMES[c["outcome"]][0]
            sig = f"Welch p = {_p(w)}" + ("" if _significant(w) else f", {_not_significant(w)}")
            out.append(f"**Differs from the paper:** {P.label(c['a'])} is not above {P.label(c['b'])} on {name}: "
                       f"{c['mean_a']:.3g} vs {c['mean_b']:.3g}, difference {_welch_text(w)} ({sig}; n = {w['n_a']}, "
                       f"{w['n_b']}). The paper: \"{c['text']}\".")
    weak = []
    for outcome, o in report["orderings"].items():
        name = P.OUTCOMES[outcome][0]
        for d in o["differs"]:
            a, b, w = d["paper_better"], d["ours_better"], d["welch"]
            if (outcome, a, b) in claimed:
                continue  # said above
            ours = f"{methods[b]['outcomes'][outcome]['mean']:.3g} vs {methods[a]['outcomes'][outcome]['mean']:.3g}"
            if _significant(w):
                out.append(f"**Order differs from the paper's Table** ({name}): the paper has {P.label(a)} better than "
                           f"{P.label(b)}; ours has {P.label(b)} better ({ours}; {P.label(a)} − {P.label(b)} "
                           f"{_welch_text(w)}, Welch p = {_p(w)}).")
            else:
                weak.append(f"{P.label(b)} better than {P.label(a)} on {name} ({ours}; {_not_significant(w)}"
                            f"{'' if w['p'] is None else f', p = {_p(w)}'})")
    if weak:
        out.append("Order differs from the paper's Table, but not significantly: " + "; ".join(weak) + ".")
    if "swaq" in methods and "dwaq" in methods:
        s, d = (methods[m]["outcomes"]["peak_level"]["mean"] for m in ("swaq", "dwaq"))
        if s is not None and d:
            rel = s / d - 1
            out.append(f"SWAQ's peak mean terrain level is {abs(rel):.1%} {'above' if rel >= 0 else 'below'} DWAQ's "
                       f"(paper: {P.PAPER_SWAQ_OVER_DWAQ_PEAK:.1%} above).")
    missing = [P.label(m) for m in (*P.SYSTEMS, *P.ABLATIONS) if m not in methods]
    if missing:
        out.append(f"No {'finished ' if not report['include_partial'] else ''}runs yet of: {', '.join(missing)} "
                   "(their rows, claims and curves are empty).")
    for d in report["protocol"]["differences"]:
        out.append(f"**Protocols differ:** {d['run']} differs from {d['reference']} in {', '.join(d['fields'])}.")
    short = [e["name"] for e in report["runs"] if e["finished"] and not e["complete"] and not e["used"]]
    if short:
        out.append(f"Stopped short of the protocol's {report['iterations']} iterations at their own count, so listed "
                   f"under Runs but not in the Table: {', '.join(short)}.")
    if report["include_partial"]:
        out.append("**Unfinished runs are included** (`--include-partial`): their outcomes cover fewer iterations.")
    if not any(x.startswith("**") for x in out):
        out.insert(0, "No claim or ordering of the paper is reversed on these runs (see the claims below for "
                      "which are significant).")
    return [f"- {x}" for x in out]


def claims(report: dict) -> list[str]:
    lines = ["| the paper says | on | A | B | A − B [95 % CI] | Welch p | n (A, B) | ours |", "|" + "---|" * 8]
    for c in report["claims"]:
        w = c["welch"]
        name = P.OUTCOMES[c["outcome"]][0]
        lines.append(f"| {P.label(c['a'])} above {P.label(c['b'])} | {name} | {_num(c['mean_a'], '.3g')} | "
                     f"{_num(c['mean_b'], '.3g')} | {_welch_text(w)} | {_p(w)} | {w['n_a']}, {w['n_b']} | "
                     f"{c['verdict']} |")
    return lines


def orderings(report: dict) -> list[str]:
    out = []
    for outcome, o in report["orderings"].items():
        if not o["paper"]:
            continue
        name = P.OUTCOMES[outcome][0]
        out.append(f"- {name} (best first): paper {' > '.join(map(P.label, o['paper']))}; "
                   f"ours {' > '.join(map(P.label, o['ours']))}")
    return out or ["- (no two systems of the paper's Table have runs yet)"]


def _together(entry: dict) -> str:
    """" (3 seeds in one program)", " (part on a card shared by 2)" or ""."""
    out = f" ({entry['group_size']} seeds in one program)" if entry["group_size"] > 1 else ""
    if entry["shared_card"] > 1:
        out += f" (part on a card shared by {entry['shared_card']})"
    return out


def _status(entry: dict, iterations: int) -> str:
    """"finished", "stopped at its own 500 (of the protocol's 6000)" or "unfinished (290/500)"."""
    if entry["complete"]:
        return "finished"
    if entry["finished"]:
        return f"stopped at its own {entry['iterations']} (of the protocol's {iterations})"
    return f"unfinished ({entry['done'] or 0}/{entry['iterations']})"


def runs_table(report: dict, key: str = "runs") -> list[str]:
    """The table of `report[key]`: the grid's runs, or the kept runs outside it ("other_runs")."""
    lines = ["| run | status | iterations | card | kept in | peak level | v_x error | final return | tracking | "
             "training time | in the Table |", "|" + "---|" * 11]
    for e in report.get(key, []):
        o = e["outcomes"]
        status = _status(e, report["iterations"])
        lines.append(f"| {e['name']} | {status} | {e['rows']} | {', '.join(map(_short_device, e['devices']))} | "
                     f"{e['source']} | {_num(o['peak_level'], '.3f')} | {_num(o['vx_error_last100'], '.3f')} | "
                     f"{_num(o['return_last100'], '.3g')} | {_num(o['tracking_last100'], '.3g')} | "
                     f"{format_duration(o['train_time_s'])}{_together(e)} | "
                     f"{'yes' if e['used'] else 'no'} |")
    return lines


def _commands(report: dict) -> list[str]:
    cmds = sorted({c for e in report["runs"] for c in e["commands"]})
    commits = sorted({c for e in report["runs"] for c in e["commits"]})
    out = [f"- `{c}`" for c in cmds] or ["- (no grid sessions recorded: these runs were trained outside the grid)"]
    if commits:
        out.append(f"- commits: {', '.join(f'`{c[:12]}`' for c in commits)}")
    return out


def _forks(e: dict) -> str:
    changes = lambda f: ", ".join(f"`{k}` {v[0]} → {v[1]}" for k, v in f["changed"].items()) or "nothing"  # noqa: E731
    return "; ".join(f"forked from {f['source']} at {f['iteration']} ({changes(f)})" for f in e["forks"])


def other_runs(report: dict) -> list[str]:
    """The kept runs outside the grid: what they are, and that the Table leaves them out."""
    others = report.get("other_runs") or []
    if not others:
        return []
    lines = ["## Kept runs outside the grid (not in the Table)", "",
             "Kept in the results folder under names the grid does not give (one-off experiments, forks "
             "of a run with a changed setting): their own outcomes, never aggregated with the grid's seeds.", "",
             *runs_table(report, "other_runs"), ""]
    lines += [f"- {e['name']} ({P.label(e['method'])}, seed {e['seed']}): {_forks(e)}" for e in others if e["forks"]]
    return lines + ([""] if any(e["forks"] for e in others) else [])


def format_markdown(report: dict) -> str:
    """report.md (module docstring)."""
    robot = report["robot"].upper()
    used = [e for e in report["runs"] if e["used"]]
    fig = report.get("figures") or {}
    lines: list[str] = [
        f"# {robot}: the paper's experiments on our runs",
        "",
        f"Made by `python -m swaqjax.experiments report --robot {report['robot']}` on {report['generated']} from "
        f"{len(used)} run(s) {'' if report['include_partial'] else 'trained to ' + str(report['iterations']) + ' iterations '}"
        f"of {len(report['runs'])} found "
        f"(`{report['sources']['runs_dir']}/`, `{report['sources']['results']}/`). Protocol: "
        f"{report['protocol']['name'] or DASH}. Every number is a mean ± 95 % confidence interval over seeds "
        "(Student t; n seeds shown; n = 1 has no interval); the paper's numbers are one run each, "
        f"{P.PAPER_ITERATIONS} iterations on an {P.PAPER_CARD} ({P.PAPER_SOURCE}).",
        *([] if report["robot"] == P.PAPER_ROBOT else [
            "", f"The paper's values are the {P.PAPER_ROBOT.upper()}'s (it reports no Table for the "
                f"{robot}): they are beside ours for scale, and its claims are tested on the {robot} as stated."]),
        "",
        "## Where our runs differ from the paper",
        "",
        *differences(report),
        "",
        "## Training outcomes and inference complexity",
        "",
        *table(report),
        "",
        "Training time: the sum of the iterations' wall time (`time/iteration_s`, compilation excluded) on the "
        "card(s) the runs recorded. Peak mean terrain level: the maximum of `terrain/mean_level` from the curriculum's first low point on (the episodes' random start levels not counted). "
        "Actor parameters and MACs: swaqjax.complexity for the runs' network config (docs/DESIGN.md, \"Methods\", "
        "says why DWAQ and the Transformer differ from the paper's).",
        *([] if not any(e["used"] and e["group_size"] > 1 for e in report["runs"]) else [
            "", "Some runs trained several seeds in one program: their training time is the whole group's "
                "(the Runs table names them)."]),
        *([] if not any(e["used"] and e["shared_card"] > 1 for e in report["runs"]) else [
            "", "Some runs trained part of their iterations beside other runs on one card (pair.sh): those "
                "iterations' wall time is the card's share, longer than alone (the Runs table names them)."]),
        "",
    ]
    if fig:
        lines += ["## Training curves", "",
                  f"![the five systems]({fig['systems']})", "",
                  f"![SWAQ and its ablations]({fig['ablations']})", "",
                  f"Mean over seeds with a 95 % t band (where at least 2 seeds reach an iteration), each run "
                  f"smoothed over {report.get('smooth', DASH)} iterations first; n in the legend."
                  + (" Dashed: runs not in the Table (below: kept runs outside the grid, grid runs short of the "
                     "protocol's iterations), each alone, never averaged in."
                     if report.get("other_runs") or any(not e["used"] for e in report["runs"]) else ""), ""]
    lines += ["## The paper's claims, tested", "", *claims(report), "",
              "A − B is in the outcome's units (for the return and the rewards: higher is better); the CI and p are "
              "Welch's (unequal variances, Welch–Satterthwaite degrees of freedom), two-sided. \"holds\" / "
              "\"reversed\": the sign of A − B, significant at p < 0.05 unless it says otherwise.", "",
              "## Orderings of the Table's columns", "", *orderings(report), "",
              "## Runs", "", *runs_table(report), "",
              *other_runs(report),
              "Made with:", "", *_commands(report), ""]
    return "\n".join(lines)
