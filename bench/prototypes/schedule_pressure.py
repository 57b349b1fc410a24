"""Prototype (not adopted): the generated straight-line C in another statement order, one meant
to keep fewer values live at once (fewer spills of the 16 SSE registers), the arithmetic unchanged.

CasADi writes a Function's algorithm depth first from its outputs, reusing work variables
(``a07=(a04*a06); ... a07=(a07-a08);``). gcc -O3 on x86-64 does not reorder straight-line code
before its register allocation (``-fschedule-insns -fsched-pressure`` made panda's τ 1,717 → 1,838,
fd 2,857 → 2,963), so the source order is the order of the live ranges. Callgrind per instruction on
panda at -O3: moves to and from the stack are 82 of FK+J's 866 instructions, 135 of M's 1,175, 274
of τ's 1,717, 535 of fd's 2,857 and 781 of C's 3,635, register-to-register copies as many again.
:func:`reorder` renames every assignment to its own variable (SSA), builds the dependency graph
(the loads of ``arg`` keep their order against the stores to ``res``) and lists it again by one of
three strategies (``STRATEGY``): "top-down" (of the statements whose operands exist, the one that
ends the most live ranges less those it starts; then the one that completes a consumer's operands;
then CasADi's order), "bottom-up" (the same backwards from the outputs) and "su" (depth first from
the outputs, each statement's operands in decreasing Sethi-Ullman number). Every operation keeps
its operands, so the results are the same bits (checked on FK+J: 100,000 seeded q, the outputs'
SHA-256 equal).

``python -m bench.prototypes.schedule_pressure [SUFFIX ...]`` prints instructions per call
(callgrind, gcc 12.2 -O3, ``_count.count``'s harness, so FK+J reads 892 / 866 here against the
bench's 911 / 870). Measured on round 24's code:

    robot   function          as emitted   top-down  bottom-up      su
    cobot7  fk_jac                   892        905        906     906
    cobot7  mass                     913        934        937     908
    cobot7  inverse_dynamics        1202       1208       1212    1230
    cobot7  forward_dynamics        2138       2164       2121    2101
    panda   fk_jac                   866        898        895     896
    panda   mass                    1175       1178       1263    1170
    panda   inverse_dynamics        1717       1649       1702    1755
    panda   forward_dynamics        2857       2823       2809    2866

No strategy wins everywhere: each helps one function (panda's τ −68 top-down, fd −48 bottom-up)
and costs others up to +88, and even the best of the four per function closes none of the missed
targets (panda τ 1,649 against 1,364, fd 2,809 against 2,718, FK+J worse). CasADi's depth-first
order is already about as good as these heuristics for gcc's allocator. Nor does a model of the
allocator predict gcc's result well enough to search orders with it: :func:`spill_cost` (Belady's
eviction on 16 registers, the sin/cos helper's temporaries counted) ranks top-down first on all
eight rows (panda τ 396 → 259 spill moves, which gcc confirms: 1,717 → 1,649), but for FK+J and
panda's M, where it also predicts fewer spills (74 → 68, 224 → 150), gcc's counts rise (866 → 898,
1,175 → 1,178).
"""
from __future__ import annotations

import re
import sys

_ASSIGN = re.compile(r"^  (a\d+|v\d+_\d+)=(.*);$")
_STORE = re.compile(r"^  if \(res\[(\d+)\]!=0\) res\[\1\]\[(\d+)\]=(a\d+|v\d+_\d+);$")
_VAR = re.compile(r"\b(a\d+|v\d+_\d+|\w+_t\d+)\b")
_DECL = re.compile(r"^  casadi_real [^;]*;$")
_CALL_DEF = re.compile(r"&(\w+_t\d+|v\d+_\d+)")
_SAFE_RHS = re.compile(r"^[\w\s()*+\-/.,&?:<>=!\[\]]*$")


STRATEGY = "su"  # "su", "bottom-up" or "top-down"


class Unsupported(Exception):
    """A body this prototype does not reorder (loops, calls into other Functions, ...)."""


def _parse(lines: list[str]):
    """[(kind, defs, names, template)] of a casadi_f0 body: kind "load" (reads arg), "store" (an
    output) or "op"; defs the variables it assigns (the lhs, and a &t of the sin/cos helper); names
    every variable of the rhs in order, which `template` has as {1}, {2}, ... ({0}: the lhs)."""
    stmts = []
    for line in lines:
        m = _STORE.match(line)
        if m:
            stmts.append(("store", [], [m.group(3)], f"  if (res[{m.group(1)}]!=0) res[{m.group(1)}][{m.group(2)}]={{1}};"))
            continue
        m = _ASSIGN.match(line)
        if not m or not _SAFE_RHS.match(m.group(2)) or "casadi_f" in m.group(2):
            raise Unsupported(line)
        lhs, rhs = m.groups()
        k = iter(range(1, 10**6))
        tmpl = "  {0}=" + _VAR.sub(lambda _: "{" + str(next(k)) + "}", rhs.replace("{", "{{").replace("}", "}}")) + ";"
        stmts.append(("load" if "arg[" in rhs else "op", [lhs] + _CALL_DEF.findall(rhs), _VAR.findall(rhs), tmpl))
    return stmts


def reorder_body(lines: list[str]) -> list[str]:
    """The statements of one straight-line body in a lower-pressure order, variables renamed."""
    stmts = _parse(lines)
    n = len(stmts)
    version: dict[str, int] = {}  # variable -> statement that defined its current value
    deps: list[set[int]] = [set() for _ in range(n)]
    operand_of: list[list[int]] = []  # per rhs variable: its defining statement (-1: a &t defined here)
    last_loads, last_stores = [], []
    for i, (kind, defs, names, _) in enumerate(stmts):
        ops = []
        for v in names:
            if v in defs[1:]:
                ops.append(-1)
                continue
            if v not in version:
                raise Unsupported(f"use before definition: {v}")
            ops.append(version[v])
            deps[i].add(version[v])
        operand_of.append(ops)
        if kind == "load":
            deps[i].update(last_stores)
            last_loads.append(i)
        elif kind == "store":
            deps[i].update(last_loads)
            last_stores.append(i)
        for v in defs:
            version[v] = i
    users: list[list[int]] = [[] for _ in range(n)]
    for i in range(n):
        for d in deps[i]:
            users[d].append(i)
    sources = [set(o for o in ops if o >= 0) for ops in operand_of]
    remaining = [0] * n  # unscheduled statements that read each statement's value(s)
    for i in range(n):
        for d in sources[i]:
            remaining[d] += 1
    if STRATEGY == "su":
        order = _su_dfs(n, deps, operand_of, stmts)
    elif STRATEGY == "bottom-up":
        order = _bottom_up(n, deps, users, sources, stmts)
    else:
        order = _top_down(n, deps, users, sources, remaining, stmts)
    if len(order) != n:  # pragma: no cover - a straight-line body has no cycle
        raise Unsupported("cycle")

    def name(o, v):
        return f"v{o}_{stmts[o][1].index(v)}"

    out = []
    for i in order:
        kind, defs, names, tmpl = stmts[i]
        args = [f"v{i}_{defs.index(v)}" if o < 0 else name(o, v) for v, o in zip(names, operand_of[i])]
        out.append(tmpl.format(f"v{i}_0" if defs else "", *args))
    return out


def _top_down(n, deps, users, sources, remaining, stmts):
    """Forward list scheduling: the ready statement that ends the most live ranges less those it starts."""
    missing = [len(deps[i]) for i in range(n)]
    ready = {i for i in range(n) if missing[i] == 0}
    order = []

    def score(i):
        frees = sum(1 for d in sources[i] if remaining[d] == 1)
        starts = 0 if stmts[i][0] == "store" or remaining[i] == 0 else len(stmts[i][1])
        completes = any(missing[u] == 1 for u in users[i])
        return (frees - starts, completes, -i)

    while ready:
        best = max(ready, key=score)
        ready.remove(best)
        order.append(best)
        for d in sources[best]:
            remaining[d] -= 1
        for u in users[best]:
            missing[u] -= 1
            if missing[u] == 0:
                ready.add(u)
    return order


def _su_dfs(n, deps, operand_of, stmts):
    """Depth first from the outputs (in their order), each statement's operands in decreasing order
    of the registers their evaluation needs (Sethi-Ullman numbers, shared values counted as trees),
    the memory-order dependencies before the data ones."""
    sys.setrecursionlimit(max(10000, 4 * n))
    need = [0] * n
    for i in range(n):  # statements come after their operands
        ops = sorted((need[o] for o in dict.fromkeys(o for o in operand_of[i] if o >= 0)), reverse=True)
        need[i] = max([1] + [r + k for k, r in enumerate(ops)])
    done = [False] * n
    order = []

    def visit(i):
        if done[i]:
            return
        done[i] = True
        data = list(dict.fromkeys(o for o in operand_of[i] if o >= 0))
        for d in sorted(deps[i] - set(data)):
            visit(d)
        for d in sorted(data, key=lambda o: -need[o]):
            visit(d)
        order.append(i)

    roots = [i for i in range(n) if stmts[i][0] == "store"] + list(range(n))
    for r in roots:
        visit(r)
    return order


def _bottom_up(n, deps, users, sources, stmts):
    """Backward list scheduling from the last statements: the one whose value dies here (its def
    ends a live range, seen backwards) and that brings the fewest new operands to life."""
    pending_users = [len(set(users[i])) for i in range(n)]
    ready = {i for i in range(n) if pending_users[i] == 0}
    live: set[int] = set()
    rev = []

    def score(i):
        kills = 1 if i in live else 0
        new = sum(1 for d in sources[i] if d not in live)
        return (kills - new, i)

    while ready:
        best = max(ready, key=score)
        ready.remove(best)
        rev.append(best)
        live.discard(best)
        live.update(sources[best])
        for d in deps[best]:
            pending_users[d] -= 1
            if pending_users[d] == 0:
                ready.add(d)
    return rev[::-1]


def reorder(src: str) -> str:
    """`src` (one generated file) with casadi_f0's straight-line body reordered (unchanged when the
    body has anything but assignments and output stores)."""
    start = src.index("static int casadi_f0(")
    open_brace = src.index("{\n", start) + 2
    end = src.index("\n  return 0;\n}\n", open_brace)
    lines = src[open_brace:end].split("\n")
    decls = [ln for ln in lines if _DECL.match(ln)]
    void = [ln for ln in lines if ln.strip().startswith("(void)")]
    body = [ln for ln in lines if ln not in decls and ln not in void]
    try:
        new = reorder_body(body)
    except Unsupported:
        return src
    names = sorted({m for ln in new for m in re.findall(r"\bv\d+_\d+\b", ln)}, key=lambda s: tuple(map(int, s[1:].split("_"))))
    decl = ["  casadi_real " + ", ".join(names[k:k + 10]) + ";" for k in range(0, len(names), 10)]
    return src[:open_brace] + "\n".join(void + decl + new) + src[end:]


def main(argv=None) -> int:
    sys.path.insert(0, __file__.rsplit("/", 1)[0])
    import _count  # noqa: E402

    from cobot_casadi.codegen import emit
    from cobot_casadi.robot import load_robot
    from cobot_casadi.symbolic.registry import FUNCTIONS

    global STRATEGY
    suffixes = (argv if argv is not None else sys.argv[1:]) or ["fk_jac", "mass", "inverse_dynamics", "forward_dynamics"]
    builders = dict(FUNCTIONS)
    emitted = emit.function_source
    strategies = ("top-down", "bottom-up", "su")
    print(f"{'robot':7s} {'function':18s} {'as emitted':>10s} " + " ".join(f"{s:>10s}" for s in strategies))
    for name in ("cobot7", "panda"):
        robot = load_robot(name)
        for s in suffixes:
            f = builders[s](robot)
            row = [_count.count(robot, f)]
            for STRATEGY in strategies:
                _count.function_source = lambda *a, **k: reorder(emitted(*a, **k))
                row.append(_count.count(robot, f))
            _count.function_source = emitted
            print(f"{name:7s} {s:18s} " + " ".join(f"{x:10.0f}" for x in row), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())


def spill_cost(lines: list[str], registers: int = 16, trig_temps: int = 7) -> int:
    """A proxy for the spill code of one listed body: Belady's allocation (evict the value used
    furthest ahead) on `registers` registers; a spilled value costs a store once (not for a load of
    arg or a constant, which are reloaded from where they are) and a load per later use; the sin/cos
    helper needs `trig_temps` more registers while it runs."""
    stmts = _parse(lines)
    version: dict[str, int] = {}
    uses_at: dict[int, list[int]] = {}
    operands = []
    for i, (kind, defs, names, _) in enumerate(stmts):
        ops = [version[v] for v in names if v not in defs[1:]]
        operands.append(ops)
        for o in ops:
            uses_at.setdefault(o, []).append(i)
        for v in defs:
            version[v] = i
    remat = {i for i, s in enumerate(stmts) if s[0] == "load" or not _VAR.search(s[3].split("=", 1)[1].replace("{0}", ""))
             and "{" not in s[3].split("=", 1)[1]}
    pos = {o: 0 for o in uses_at}
    resident: set[int] = set()
    stored: set[int] = set()
    cost = 0

    def next_use(v, now):
        lst = uses_at.get(v, [])
        while pos[v] < len(lst) and lst[pos[v]] < now:
            pos[v] += 1
        return lst[pos[v]] if pos[v] < len(lst) else 10**9

    def make_room(k, now, keep):
        nonlocal cost
        while len(resident) > registers - k:
            victim = max((v for v in resident if v not in keep), key=lambda v: next_use(v, now), default=None)
            if victim is None:
                return
            resident.discard(victim)
            if next_use(victim, now) < 10**9 and victim not in stored and victim not in remat:
                stored.add(victim)
                cost += 1

    for i, (kind, defs, names, tmpl) in enumerate(stmts):
        ops = set(operands[i])
        for o in ops:
            if o not in resident:
                make_room(1, i, ops)
                resident.add(o)
                cost += 1
        for v in list(resident):
            if next_use(v, i + 1) >= 10**9:
                resident.discard(v)
        if "sincos" in tmpl or "cossin" in tmpl:
            make_room(trig_temps, i, set())
        if kind != "store" and uses_at.get(i):
            make_room(1, i, set())
            resident.add(i)
    return cost
