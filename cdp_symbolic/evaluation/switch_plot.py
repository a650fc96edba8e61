"""The belief in the old and the new goal around a goal switch (issue 14), averaged.

Each switched episode is replayed through the exact filter the robot used (the same
hazard and epsilon), and the belief in the goal the human left and in the goal it
took up is read after every human step, indexed by the step's offset from the switch
(offset 1: the first step under the new goal). Only the episode's last switch counts.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from cdp_symbolic.grounding.task import GroundTask
from cdp_symbolic.inference.tracker import Tracker
from cdp_symbolic.policies.bank import PolicyBank
from cdp_symbolic.scenarios.collab import Episode

BEFORE, AFTER = 3, 10  # human steps shown before and after the switch


def belief_around_switch(
    task: GroundTask,
    bank: PolicyBank,
    episodes: Sequence[Episode],
    hazard: float,
    epsilon: float,
) -> dict[str, dict[str, Any]]:
    """Per method: offsets, the mean belief in the old and the new goal, and how many
    episodes reached each offset. Methods with no switched episode are left out."""
    sums: dict[str, dict[int, list[float]]] = {}
    for ep in episodes:
        if not ep.switches:
            continue
        last = ep.switches[-1]
        old, new = bank.index(last.previous), bank.index(last.goal)
        tr = Tracker(task, bank, human=ep.human, epsilon=epsilon, hazard=hazard)
        per = sums.setdefault(ep.method, {})
        turns = ((t.agent, t.step) for t in ep.turns)
        for k, (_, belief) in enumerate(tr.human_beliefs(turns), start=1):
            off = k - last.human_turn + 1
            if -BEFORE < off <= AFTER:
                acc = per.setdefault(off, [0.0, 0.0, 0])
                acc[0] += float(belief[old])
                acc[1] += float(belief[new])
                acc[2] += 1
    out = {}
    for method, per in sums.items():
        offs = sorted(per)
        out[method] = {
            "offsets": offs,
            "old": [per[o][0] / per[o][2] for o in offs],
            "new": [per[o][1] / per[o][2] for o in offs],
            "episodes": [per[o][2] for o in offs],
        }
    return out


def switch_chart(trace: dict[str, dict[str, Any]], title: str) -> bytes:
    """Solid: the belief in the new goal; dashed: in the goal the human left."""
    import io

    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 3.8))
    ax = fig.subplots()
    for i, (method, t) in enumerate(trace.items()):
        ax.plot(t["offsets"], t["new"], "-o", ms=3, color=f"C{i}", label=f"{method}: new goal")
        ax.plot(t["offsets"], t["old"], "--", color=f"C{i}", label=f"{method}: old goal")
    ax.axvline(0.5, color="0.5", lw=0.8)
    ax.set_xlabel("human steps from the switch (1 = the first step under the new goal)")
    ax.set_ylabel("mean belief b(g | H)")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, metadata={"Software": None})
    return buf.getvalue()
