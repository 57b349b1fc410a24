"""Sizes of the control library on the Cortex-M4F (``make sizes``; Python standard library only).

For each build variant (arm-float, arm = double) it prints, in bytes:

* the control library (path + IK + control law + fault reaction: cobot_path, cobot_ctrl and the
  generated ik_step, ik_step_rate, computed_torque, gravity and, unless the variant's name ends in
  ``-noqp`` (built with -DCOBOT_IK_QP_ENABLED=0), ik_step_qp; the plant is not in it) linked as a
  firmware links it (``ld -r --gc-sections`` rooted at the public functions): .text (code +
  read-only data), .data, .bss;
* the smallest firmware image (library + libm + startup, ``firmware.elf``): .text, .data, .bss, and
  the libm part of its .text;
* ``sizeof(cobot_ctrl)``, the RAM of one controller (the caller's static instance);
* the worst-case stack of ``<robot>_ctrl_step`` and ``<robot>_ctrl_init``: the longest call chain of
  the ``-fstack-usage`` frames (from ``-fcallgraph-info=su``), libm leaf calls not included (their
  measured total is in ``make bench``);
* flash = library .text + .data, RAM = sizeof(cobot_ctrl) + .data + .bss + worst-case stack, against
  the targets 64 KiB and 8 KiB. The exit status gates the float build without the QP (the firmware
  that needs only the paper's method); the float build with the QP is reported against the same
  targets.
"""
from __future__ import annotations

import argparse
import re
import subprocess
import sys
from pathlib import Path

FLASH_TARGET = 64 * 1024
RAM_TARGET = 8 * 1024
LIB_SOURCES = ("cobot_path", "cobot_ctrl")
GEN_CTRL = ("ik_step", "ik_step_rate", "computed_torque", "gravity")
ROOTS = ("ctrl_step", "ctrl_init", "ctrl_step_target", "ctrl_step_setpoint")  # after the robot prefix: cobot7_ctrl_step
LIBM = re.compile(r"^(__ieee754_|__kernel_|__math_|__sin|__cos|__rem_pio|sinf?$|cosf?$|tanf?$|atan2f?$|atanf?$|"
                  r"sqrtf?$|fabsf?$|hypotf?$|scalbnf?$|floorf?$|__fpclassify|__aeabi_d|__aeabi_f|__aeabi_i|"
                  r"__aeabi_l|__aeabi_ui|__aeabi_ul|__aeabi_cdc|__aeabi_cdr|__aeabi_cfc|__aeabi_cfr|__adddf|"
                  r"__subdf|__muldf|__divdf|__cmpdf|__eqdf|__nedf|__ltdf|__ledf|__gtdf|__gedf|__unorddf|"
                  r"__float|__fix|__extend|__trunc|__aeabi_dadd|__aeabi_dsub|__aeabi_drsub|__aeabi_d2)")


def section_sizes(size_tool: str, path: Path) -> dict[str, int]:
    """(text, data, bss) of an object or ELF from ``size -A`` (debug and note sections ignored)."""
    out = subprocess.run([size_tool, "-A", str(path)], check=True, capture_output=True, text=True).stdout
    tot = {"text": 0, "data": 0, "bss": 0}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) < 2 or not parts[1].isdigit():
            continue
        name, size = parts[0], int(parts[1])
        if name.startswith((".text", ".rodata", ".vectors", ".ARM.exidx", ".ARM.extab", ".init_array", ".fini_array",
                            ".preinit_array")):
            tot["text"] += size
        elif name.startswith(".data"):
            tot["data"] += size
        elif name.startswith((".bss", "COMMON")):
            tot["bss"] += size
    return tot


def symbol_sizes(nm_tool: str, path: Path) -> dict[str, int]:
    out = subprocess.run([nm_tool, "-S", "--size-sort", str(path)], check=True, capture_output=True, text=True).stdout
    sizes = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 4:
            sizes[parts[3]] = int(parts[1], 16)
    return sizes


NODE = re.compile(r'node: \{ title: "([^"]+)" label: "([^"]*)"')
EDGE = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')


def call_graph(ci_files: list[Path]) -> tuple[dict[str, int], dict[str, set[str]], dict[str, str]]:
    """Stack frame per function, call edges, and the stack qualifier (static/dynamic) per function."""
    frames, edges, kinds = {}, {}, {}
    for ci in ci_files:
        for line in ci.read_text().splitlines():
            m = NODE.search(line)
            if m:
                title, label = m.groups()
                b = re.search(r"\\n(\d+) bytes \(([^)]*)\)", label)
                if b:
                    frames[title] = int(b.group(1))
                    kinds[title] = b.group(2)
                continue
            m = EDGE.search(line)
            if m:
                edges.setdefault(m.group(1), set()).add(m.group(2))
    return frames, edges, kinds


def worst_stack(root: str, frames, edges, unknown: set[str], seen=()) -> tuple[int, list[str]]:
    """Largest sum of frames along a call chain from `root` (no recursion in this code: a cycle aborts)."""
    if root in seen:
        raise RuntimeError(f"recursion through {root}: no static stack bound")
    if root not in frames:
        unknown.add(root)
        return 0, [root]
    best, chain = 0, []
    for callee in sorted(edges.get(root, ())):
        s, c = worst_stack(callee, frames, edges, unknown, seen + (root,))
        if s > best or not chain:
            best, chain = s, c
    return frames[root] + best, [root] + chain


def report(variant: str, build: Path, robot: str, size_tool: str, nm_tool: str) -> dict:
    d = build / variant
    lib = section_sizes(size_tool, d / "ctrl_lib.o")
    fw = section_sizes(size_tool, d / "firmware.elf")
    fw_syms = symbol_sizes(nm_tool, d / "firmware.elf")
    libm = sum(s for name, s in fw_syms.items() if LIBM.match(name))
    probe = symbol_sizes(nm_tool, d / "sizes_probe.o")
    gen = GEN_CTRL if variant.endswith("-noqp") else GEN_CTRL + ("ik_step_qp",)
    ci = [d / f"{s}.ci" for s in LIB_SOURCES] + [d / f"{robot}_{g}.ci" for g in gen]
    frames, edges, kinds = call_graph(ci)
    stacks = {}
    for name in ROOTS:
        root = f"{robot}_{name}"
        unknown: set[str] = set()
        total, chain = worst_stack(root, frames, edges, unknown)
        dynamic = [f for f in chain if "dynamic" in kinds.get(f, "")]
        stacks[name] = {"bytes": total, "chain": [c for c in chain if c in frames],
                        "not_counted": sorted(u for u in unknown if u != "memcpy"), "dynamic": dynamic}
    ctrl = probe[f"{robot}_sizeof_ctrl"]
    stack = max(s["bytes"] for s in stacks.values())
    flash = lib["text"] + lib["data"]
    ram = ctrl + lib["data"] + lib["bss"] + stack
    return {"variant": variant, "lib": lib, "firmware": fw, "libm_text": libm, "sizeof_ctrl": ctrl,
            "sizeof_params": probe[f"{robot}_sizeof_params"], "sizeof_work": probe[f"{robot}_sizeof_work"],
            "stacks": stacks, "flash": flash, "ram": ram}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("variants", nargs="+")
    ap.add_argument("--size", default="arm-none-eabi-size")
    ap.add_argument("--nm", default="arm-none-eabi-nm")
    ap.add_argument("--build", default="build", type=Path)
    ap.add_argument("--robot", default="cobot7")
    args = ap.parse_args(argv)
    ok = True
    print("| build | lib .text | lib .data | lib .bss | stack step / init | sizeof(cobot_ctrl) | flash (target 64 KiB) "
          "| RAM (target 8 KiB) | firmware .text (of it libm + libgcc) | firmware .data + .bss |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    rows = []
    for v in args.variants:
        r = report(v, args.build, args.robot, args.size, args.nm)
        rows.append(r)
        real = "float" if "float" in v else "double"
        label = real + (", no QP" if v.endswith("-noqp") else ", with QP")
        s = r["stacks"]
        flash_ok = r["flash"] <= FLASH_TARGET
        ram_ok = r["ram"] <= RAM_TARGET
        if real == "float" and v.endswith("-noqp"):
            ok = ok and flash_ok and ram_ok
        print(f"| Cortex-M4F, {label} | {r['lib']['text']} | {r['lib']['data']} | {r['lib']['bss']} | "
              f"{s['ctrl_step']['bytes']} / {s['ctrl_init']['bytes']} | {r['sizeof_ctrl']} | "
              f"{r['flash']} ({'ok' if flash_ok else 'over'}) | {r['ram']} ({'ok' if ram_ok else 'over'}) | "
              f"{r['firmware']['text']} ({r['libm_text']}) | {r['firmware']['data']} + {r['firmware']['bss']} |")
    for r in rows:
        s = r["stacks"]["ctrl_step"]
        print(f"{r['variant']}: worst stack chain of {args.robot}_ctrl_step: {' -> '.join(s['chain'])} = {s['bytes']} bytes; "
              f"not counted (libm/library leaves): {', '.join(s['not_counted']) or 'none'}"
              f"{'; dynamic frames: ' + ', '.join(s['dynamic']) if s['dynamic'] else ''}")
    print("sizes: flash = library .text + .data; RAM = sizeof(cobot_ctrl) + library .data + .bss + worst-case stack; "
          f"float build without the QP {'within' if ok else 'OVER'} the targets (flash <= {FLASH_TARGET}, RAM <= {RAM_TARGET})")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
