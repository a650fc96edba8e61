"""``cdp diagnose``'s report: the terminal tables, ``diagnose.md`` and the two PNGs."""

from __future__ import annotations

from typing import Any

from cdp_symbolic.commands.output import console, table


def _short(steps: list[str], limit: int = 6) -> str:
    if len(steps) <= limit:
        return " ".join(steps) or "(none: they differ at the first step)"
    return " ".join(steps[:3]) + f" ... ({len(steps) - 5} more) ... " + " ".join(steps[-2:])


def _rows(data: dict[str, Any]) -> list[list[Any]]:
    ci = data.get("ci")
    rows = []
    for g in data["goals"]:
        rev = data["revealing_steps"][g]
        shown = ", ".join(f"{s} {p:.2f}" for s, p in list(rev.items())[:3])
        e, p = f"{data['expected_id_steps'][g]:.2f}", f"{data['p_identified_before_end'][g]:.3f}"
        if ci is not None:
            (e_lo, e_hi), (p_lo, p_hi) = (
                ci["expected_id_steps"][g],
                ci["p_identified_before_end"][g],
            )
            e, p = f"{e} [{e_lo:.2f}, {e_hi:.2f}]", f"{p} [{p_lo:.3f}, {p_hi:.3f}]"
        rows.append(
            [
                g,
                f"{data['length'][g]:g}",
                e,
                f"{data['id_ratio'][g]:.2f}",
                p,
                (shown + (" ..." if len(rev) > 3 else "")) or "-",
            ]
        )
    return rows


_COLUMNS = [
    "goal",
    "|g|",
    "E[T_id]",
    "E[T_id]/|g|",
    "P(T_id<|g|)",
    "revealing steps (first-seen mass)",
]
_ROBOT_COLUMNS = ["goal", "passive E[T_id]", "with robot (mean ± se)", "difference", "episodes"]


def _header(data: dict[str, Any], name: str, seconds: float | None = None) -> list[str]:
    took = "" if seconds is None else f" in {seconds:.2f} s"
    n = len(data["goals"])
    if data["method"] == "exact":
        return [
            f"{name}: {n} goals; wcd_max = {data['wcd_max']}; exact pass over "
            f"{data['states']:,} (D, L) states{took}"
        ]
    return [
        f"{name}: {n} goals; MONTE CARLO ({data['samples']:,} samples per goal, 95 % CI, "
        f"seed {data['seed']}){took}",
        f"the exact pass passed --max-states {data['state_limit']:,} (D, L) states; "
        "every value below is an estimate",
        f"wcd_max >= {data['wcd_max']}: wcd here is the longest common prefix among the "
        "sampled sequences, a lower bound on the exact wcd",
    ]


def _robot_title(w: dict[str, Any]) -> str:
    return (
        f"with robot {w['method']} ({w['trials']} episodes per goal, seed {w['seed']}; "
        "T_id = human steps until only the true goal has b > 0; passive = "
        f"{w['passive_method']})"
    )


def _robot_rows(w: dict[str, Any]) -> list[list[Any]]:
    return [
        [
            g,
            f"{r['passive']:.2f}",
            f"{r['simulated']:.2f} ± {r['se']:.2f}",
            f"{r['difference']:+.2f}",
            len(r["t_id"]),
        ]
        for g, r in w["goals"].items()
    ]


def print_report(data: dict[str, Any], name: str, seconds: float, out: str | None) -> None:
    c = console()
    for line in _header(data, name, seconds):
        c.print(line)
    lower = " (lower bounds from the samples)" if data["method"] != "exact" else ""
    c.print(
        table(
            f"most ambiguous pairs (wcd = longest common prefix){lower}",
            ["goals", "wcd", "witness prefix"],
            [
                [" / ".join(p["goals"]), p["wcd"], _short(p["witness"])]
                for p in data["most_ambiguous"]
            ],
        )
    )
    never = data["never_identified_early"]
    seen = " in the samples" if data["method"] != "exact" else ""
    c.print(f"never identified before completion{seen}: " + (", ".join(never) if never else "none"))
    how = (
        "exact"
        if data["method"] == "exact"
        else f"Monte Carlo, {data['samples']:,} samples per goal, 95 % CI"
    )
    c.print(
        table(
            f"passive identification (human alone, uniform linearization; {how})",
            _COLUMNS,
            _rows(data),
        )
    )
    ets = data["expected_id_steps"].values()
    c.print(f"E[T_id] ranges from {min(ets):.2f} to {max(ets):.2f} steps")
    if "with_robot" in data:
        c.print(
            table(_robot_title(data["with_robot"]), _ROBOT_COLUMNS, _robot_rows(data["with_robot"]))
        )
    if out is not None:
        c.print(f"wrote {out}/diagnose.json, diagnose.md, wcd_heatmap.png, id_ratio.png")


def _md_row(cells: list[Any]) -> str:
    """A Markdown table row; a ``|`` inside a cell (``|g|``) is escaped."""
    return "| " + " | ".join(str(x).replace("|", "\\|") for x in cells) + " |"


def markdown(data: dict[str, Any], name: str) -> str:
    """diagnose.md: the report as Markdown tables."""
    lines = [
        f"# Distinctiveness of {name}",
        "",
        *(line + "." for line in _header(data, name)),
        "",
        "## Most ambiguous pairs",
        "",
        "| goals | wcd | witness prefix |",
        "|---|---|---|",
    ]
    for p in data["most_ambiguous"]:
        lines.append(_md_row([" / ".join(p["goals"]), p["wcd"], " ".join(p["witness"])]))
    never = data["never_identified_early"]
    lines += [
        "",
        "Never identified before completion: " + (", ".join(never) or "none") + ".",
        "",
        "## Passive identification",
        "",
        _md_row(_COLUMNS),
        "|" + "---|" * len(_COLUMNS),
    ]
    lines += [_md_row(row) for row in _rows(data)]
    if "with_robot" in data:
        w = data["with_robot"]
        lines += [
            "",
            "## " + _robot_title(w),
            "",
            _md_row(_ROBOT_COLUMNS),
            "|" + "---|" * len(_ROBOT_COLUMNS),
        ]
        lines += [_md_row(row) for row in _robot_rows(w)]
    return "\n".join(lines) + "\n"


def _cluster_order(data: dict[str, Any]) -> list[int]:
    """Goals ordered by average-linkage clustering on 1 - wcd / min(|g1|, |g2|)."""
    n = len(data["goals"])
    if n < 3:
        return list(range(n))
    from scipy.cluster.hierarchy import leaves_list, linkage
    from scipy.spatial.distance import squareform

    wcd = data["wcd"]
    dist = [
        [0.0 if i == j else 1.0 - wcd[i][j] / max(1, min(wcd[i][i], wcd[j][j])) for j in range(n)]
        for i in range(n)
    ]
    return [
        int(i) for i in leaves_list(linkage(squareform(dist), "average", optimal_ordering=True))
    ]


def _png(fig: Any) -> bytes:
    import io

    buf = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buf, format="png", dpi=110, metadata={"Software": None})
    return buf.getvalue()


def wcd_heatmap(data: dict[str, Any], name: str) -> bytes:
    """The wcd matrix with goals clustered: PNG bytes."""
    from matplotlib import colormaps
    from matplotlib.figure import Figure  # no pyplot state, no backend switch

    order = _cluster_order(data)
    labels = [data["goals"][i] for i in order]
    mat = [[data["wcd"][i][j] for j in order] for i in order]
    n = len(order)
    size = max(4.0, 0.28 * n + 2.5)
    fig = Figure(figsize=(size + 1, size))
    ax = fig.subplots()
    # the diagonal (|g|) would swamp the colour scale: grey it out
    import numpy as np

    masked = np.ma.masked_array(np.array(mat, dtype=float), mask=np.eye(n, dtype=bool))
    cmap = colormaps["viridis"].with_extremes(bad="0.85")
    im = ax.imshow(masked, cmap=cmap, vmin=0)
    ax.set_xticks(range(n))
    ax.set_yticks(range(n))
    ax.set_xticklabels(labels, rotation=70, ha="right", fontsize=7)
    ax.set_yticklabels(labels, fontsize=7)
    if n <= 12:
        for i in range(n):
            for j in range(n):
                ax.text(j, i, str(mat[i][j]), ha="center", va="center", fontsize=7, color="w")
    fig.colorbar(im, ax=ax, label="wcd (longest common prefix; grey diagonal = the goal)")
    ax.set_title(f"{name}: worst-case distinctiveness", fontsize=10)
    return _png(fig)


def ratio_chart(data: dict[str, Any], name: str) -> bytes:
    """E[T_id] / |g| per goal, with P(T_id < |g|) as a marker: PNG bytes."""
    from matplotlib.figure import Figure  # no pyplot state, no backend switch

    goals = data["goals"]
    n = len(goals)
    fig = Figure(figsize=(max(4.0, 0.3 * n + 2), 3.6))
    ax = fig.subplots()
    ax.bar(range(n), [data["id_ratio"][g] for g in goals], color="C0", label="E[T_id] / |g|")
    ax.plot(
        range(n),
        [data["p_identified_before_end"][g] for g in goals],
        "C1o",
        ms=4,
        label="P(T_id < |g|)",
    )
    ax.set_xticks(range(n))
    ax.set_xticklabels(goals, rotation=70, ha="right", fontsize=7)
    ax.set_ylim(0, 1.05)
    ax.legend(fontsize=7, loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=2, frameon=False)
    ax.set_title(f"{name}: passive identification time", fontsize=10, loc="right")
    return _png(fig)
