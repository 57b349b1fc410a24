"""Tables of a run with the peers (``python -m bench --peers``) and the issue's targets, as Markdown.

The targets are instruction-count ratios (ours / baseline, callgrind, the deterministic figure),
evaluated on the headline run (``-O3`` both sides) on cobot7 and panda. Time ratios are shown next
to them, never asserted. A baseline that is the *best* of several peers is the smallest count among
those whose compiled C equals ours (≤ 1e-12); which one it is is named.
"""
from __future__ import annotations

from dataclasses import dataclass

from . import peers as pr
from .report import fmt_instr, fmt_ns

FUNCTION_LABELS = {"fk_jac": "FK+J", "mass": "M", "gravity": "g", "coriolis": "C", "inverse_dynamics": "τ",
                   "forward_dynamics": "fd", "inverse_dynamics_derivatives": "∂τ/∂q, ∂τ/∂q̇",
                   "forward_dynamics_derivatives": "∂q̈/∂q, ∂q̈/∂q̇, M⁻¹ (fd derivatives)",
                   "plant_rk4_jacobian": "RK4 step Jacobian"}
PIN_CALLS = {"fk_jac": "computeJointJacobians + getFrameJacobian", "mass": "crba", "gravity": "computeGeneralizedGravity",
             "coriolis": "computeCoriolisMatrix", "inverse_dynamics": "rnea", "forward_dynamics": "aba",
             "inverse_dynamics_derivatives": "computeRNEADerivatives",
             "forward_dynamics_derivatives": "computeABADerivatives",
             "plant_rk4_jacobian": "4 × computeABADerivatives + stage products"}
CASADI_PEERS = ("pinsx", "pinsxs", "adam")
JAC_PEERS = ("pinsxj", "pinsxsj")
CG_PEERS = ("cg", "cgs", "cgn")
SHORT = {"pinsx": "Pin-SX", "pinsxs": "Pin-SX snapped", "pinsxj": "jac(Pin-SX)", "pinsxsj": "jac(Pin-SX snapped)",
         "adam": "ADAM", "cg": "Pin+CppADCG", "cgs": "Pin+CppADCG snapped", "cgn": "CppADCG, Pinocchio's classes"}
ROBOTS = ("cobot7", "panda")


@dataclass(frozen=True)
class Target:
    group: str
    bounds: dict[str, float]  # suffix -> ratio bound
    baseline: str  # "pinocchio" or "peers"
    peers: tuple[str, ...] = ()
    variant: str = "natural"
    excluding_libm: bool = False


_SIX = ("fk_jac", "mass", "gravity", "coriolis", "inverse_dynamics", "forward_dynamics")
TARGETS = (
    Target("vs the best CasADi-codegen peer as built (min of Pin-SX, Pin-SX snapped, ADAM; their C as written, libm trig)",
           {"fk_jac": 0.6, "mass": 0.6, "coriolis": 0.6, "inverse_dynamics": 0.6, "forward_dynamics": 0.6,
            "gravity": 0.8}, "peers", CASADI_PEERS),
    Target("same trig both sides, libm excluded: vs the best CasADi-codegen peer with our inline sin/cos "
           "(derivatives: also the jac(Pin-SX) peers)",
           {s: 0.8 for s in pr.FUNCTIONS}, "peers", CASADI_PEERS + JAC_PEERS, "sametrig", True),
    Target("vs templated Pinocchio C++, both at -O3",
           {"fk_jac": 0.25, "mass": 0.15, "gravity": 0.2, "coriolis": 0.35, "inverse_dynamics": 0.2,
            "forward_dynamics": 0.15}, "pinocchio"),
    Target("vs Pinocchio's CppADCodeGen as built (min of Pin+CppADCG, snapped, Pinocchio's CodeGen classes)",
           {"inverse_dynamics": 0.8, "mass": 0.8, "forward_dynamics": 0.8}, "peers", CG_PEERS),
    Target("derivatives vs computeRNEADerivatives / computeABADerivatives (templated C++, both at -O3; the RK4 "
           "Jacobian vs 4 computeABADerivatives and the stage products)",
           {"inverse_dynamics_derivatives": 0.3, "forward_dynamics_derivatives": 0.3, "plant_rk4_jacobian": 0.3},
           "pinocchio"),
    Target("derivatives vs the CasADi Jacobian of Pinocchio-in-SX (min of jac(Pin-SX), jac(Pin-SX snapped))",
           {"inverse_dynamics_derivatives": 0.6, "forward_dynamics_derivatives": 0.6, "plant_rk4_jacobian": 0.6},
           "peers", JAC_PEERS),
)


def _peer_fig(fig: dict, peer: str, variant: str) -> dict | None:
    return (fig.get("peers") or {}).get(f"{peer}.{variant}")


def _instr(fig: dict | None, excluding_libm: bool = False) -> float | None:
    if not fig or fig.get("instructions") is None:
        return None
    return fig["instructions"] - ((fig.get("libm_instructions") or 0.0) if excluding_libm else 0.0)


def _ours(fig: dict, excluding_libm: bool = False) -> float | None:
    v = fig.get("ours_instructions")
    if v is None:
        return None
    return v - ((fig.get("ours_libm_instructions") or 0.0) if excluding_libm else 0.0)


def baseline(fig: dict, target: Target) -> tuple[str | None, float | None, float | None]:
    """(the baseline's name, its instructions, its ns) for one function's figures."""
    if target.baseline == "pinocchio":
        v = fig.get("pinocchio_instructions")
        if v is not None and target.excluding_libm:
            v -= fig.get("pinocchio_libm_instructions") or 0.0
        return ("Pinocchio C++" if v is not None else None), v, fig.get("pinocchio_ns")
    best = (None, None, None)
    for peer in target.peers:
        pf = _peer_fig(fig, peer, target.variant)
        v = _instr(pf, target.excluding_libm)
        if v is None or not pf.get("equal", False):
            continue
        if best[1] is None or v < best[1]:
            best = (SHORT[peer], v, pf.get("ns"))
    return best


def target_rows(results: dict, robots=ROBOTS) -> list[dict]:
    """Every (target, robot, function) with its figures: ours, baseline, ratio, bound, verdict."""
    rows = []
    for t in TARGETS:
        for robot in robots:
            per = results.get(robot) or {}
            for suffix, bound in t.bounds.items():
                fig = per.get(suffix)
                if fig is None:
                    continue
                name, base, base_ns = baseline(fig, t)
                ours = _ours(fig, t.excluding_libm)
                ratio = ours / base if ours is not None and base else None
                ns_ratio = fig["ours_ns"] / base_ns if fig.get("ours_ns") and base_ns else None
                rows.append({"group": t.group, "robot": robot, "suffix": suffix, "ours": ours, "baseline": name,
                             "baseline_instructions": base, "ratio": ratio, "ns_ratio": ns_ratio, "bound": bound,
                             "met": None if ratio is None else ratio <= bound,
                             "needed": None if base is None else bound * base})
    return rows


def _verdict(r: dict) -> str:
    if r["met"] is None:
        return "not measured"
    if r["met"]:
        return "met"
    return f"**missed** by {100 * (r['ratio'] / r['bound'] - 1):.0f} % (needs ≤ {fmt_instr(r['needed'])}, −{fmt_instr(r['ours'] - r['needed'])})"


def targets_markdown(results: dict, robots=ROBOTS) -> str:
    """One table per target group: robot, function, ours, baseline (which), ratio, bound, verdict."""
    out = []
    rows = target_rows(results, robots)
    for t in TARGETS:
        mine = [r for r in rows if r["group"] == t.group]
        if not mine:
            continue
        out += [f"**{t.group}**", "", "| robot | function | ours instr | baseline | baseline instr | ratio (instr) | "
                "ratio (time) | target | verdict |", "|:---|:---|---:|:---|---:|---:|---:|---:|:---|"]
        for r in mine:
            out.append(f"| {r['robot']} | {FUNCTION_LABELS[r['suffix']]} | {fmt_instr(r['ours'])} | {r['baseline'] or '-'} | "
                       f"{fmt_instr(r['baseline_instructions'])} | {_x(r['ratio'])} | {_x(r['ns_ratio'])} | "
                       f"≤ {r['bound']:g}× | {_verdict(r)} |")
        out.append("")
    met = sum(1 for r in rows if r["met"])
    missed = sum(1 for r in rows if r["met"] is False)
    out.append(f"{met} of {met + missed} targets met, {missed} missed (instruction counts, {results.get('flags', '?')}).")
    return "\n".join(out)


def _x(v: float | None) -> str:
    return "-" if v is None else f"{v:.2f}×"


def peers_in(results: dict, robot: str, variant: str) -> list[str]:
    seen = []
    for fig in (results.get(robot) or {}).values():
        for impl in (fig.get("peers") or {}):
            peer, _, var = impl.partition(".")
            if var == variant and peer not in seen:
                seen.append(peer)
    return [p for p in pr.PEERS if p in seen]


def peer_table(results: dict, robot: str, variant: str, metric: str = "instructions") -> str:
    """Rows: our functions with peers; columns: ours, (Pinocchio C++ in the natural table), each peer.
    ✗ marks a compiled peer whose outputs differ from ours by more than 1e-12."""
    per = results.get(robot) or {}
    peers = peers_in(results, robot, variant)
    with_pin = variant == "natural"
    fmt = fmt_instr if metric == "instructions" else fmt_ns
    head = ["function", "ours", *(["Pinocchio C++"] if with_pin else []), *[SHORT[p] for p in peers]]
    out = ["| " + " | ".join(head) + " |", "|:---|" + "---:|" * (len(head) - 1)]
    for suffix in pr.FUNCTIONS:
        fig = per.get(suffix)
        if not fig:
            continue
        cells = [FUNCTION_LABELS[suffix], fmt(fig.get(f"ours_{'instructions' if metric == 'instructions' else 'ns'}"))]
        if with_pin:
            cells.append(fmt(fig.get("pinocchio_instructions" if metric == "instructions" else "pinocchio_ns")))
        for p in peers:
            pf = _peer_fig(fig, p, variant)
            if not pf:
                cells.append("—")
                continue
            v = pf.get("instructions" if metric == "instructions" else "ns")
            cells.append(fmt(v) + ("" if pf.get("equal", True) else " ✗"))
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out)


def equality_table(results: dict, robot: str) -> str:
    """Worst max |Δ| / max(1, max |ours|) of each compiled peer against our C (over the variants)."""
    per = results.get(robot) or {}
    peers = [p for p in pr.PEERS if any(_peer_fig(f, p, v) for f in per.values() for v in pr.VARIANTS)]
    head = ["function", *[SHORT[p] for p in peers]]
    out = ["| " + " | ".join(head) + " |", "|:---|" + "---:|" * (len(head) - 1)]
    for suffix in pr.FUNCTIONS:
        fig = per.get(suffix)
        if not fig:
            continue
        cells = [FUNCTION_LABELS[suffix]]
        for p in peers:
            vals = [pf["max_rel_diff"] for v in pr.VARIANTS if (pf := _peer_fig(fig, p, v)) and pf.get("max_rel_diff") is not None]
            cells.append(f"{max(vals):.0e}" if vals else "—")
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out)


def compile_table(results: dict, robot: str, variant: str = "natural") -> str:
    """C size and compile seconds of each peer's functions (this run's flags), and ours."""
    per = results.get(robot) or {}
    peers = peers_in(results, robot, variant)
    head = ["function", *[SHORT[p] for p in peers]]
    out = ["| " + " | ".join(head) + " |", "|:---|" + "---:|" * (len(head) - 1)]
    for suffix in pr.FUNCTIONS:
        fig = per.get(suffix)
        if not fig:
            continue
        cells = [FUNCTION_LABELS[suffix]]
        for p in peers:
            pf = _peer_fig(fig, p, variant)
            cells.append("—" if not pf else f"{pf.get('c_bytes', 0) / 1024:.0f} kB, {pf.get('compile_s', 0):.1f} s")
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out)


def peers_markdown(results: dict, robots=ROBOTS, variants=pr.VARIANTS) -> str:
    out = []
    for robot in robots:
        if robot not in results:
            continue
        for variant in variants:
            if not peers_in(results, robot, variant):
                continue
            what = ("the peers' C as they write it (libm sin/cos); Pinocchio C++ templated on double"
                    if variant == "natural" else "every sin/cos of the peers' C replaced by our inline sin/cos (ours as shipped)")
            out += [f"**{robot}, `{results['flags']}`, {variant}**: {what}. Instructions per call:", "",
                    peer_table(results, robot, variant), ""]
    return "\n".join(out)
