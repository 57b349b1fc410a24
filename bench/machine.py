"""What the figures were measured on: CPU, cores, kernel, compiler, valgrind."""
from __future__ import annotations

import os
import platform
import shutil
import subprocess
from pathlib import Path


def _cpuinfo() -> list[dict[str, str]]:
    try:
        text = Path("/proc/cpuinfo").read_text(encoding="utf-8", errors="replace")
    except OSError:
        return []
    cpus = []
    for block in text.strip().split("\n\n"):
        entry = {}
        for line in block.splitlines():
            if ":" in line:
                k, v = line.split(":", 1)
                entry[k.strip()] = v.strip()
        if entry:
            cpus.append(entry)
    return cpus


def tool_version(cmd: list[str]) -> str | None:
    """First line of `cmd` (e.g. ``gcc --version``), or None when it cannot be run."""
    if shutil.which(cmd[0]) is None:
        return None
    try:
        res = subprocess.run(cmd, check=True, capture_output=True, text=True)
    except (OSError, subprocess.CalledProcessError):
        return None
    lines = (res.stdout or res.stderr).strip().splitlines()
    return lines[0] if lines else None


def machine_info(cc: str) -> dict:
    cpus = _cpuinfo()
    first = cpus[0] if cpus else {}
    cores = {(c.get("physical id"), c.get("core id")) for c in cpus if "core id" in c}
    governor = None
    gov = Path("/sys/devices/system/cpu/cpu0/cpufreq/scaling_governor")
    if gov.exists():
        governor = gov.read_text().strip()
    try:
        import casadi

        casadi_version = casadi.__version__
    except ImportError:  # pragma: no cover
        casadi_version = None
    return {
        "cpu_model": first.get("model name") or platform.processor() or platform.machine(),
        "logical_cpus": os.cpu_count(),
        "physical_cores": len(cores) or None,
        "cpu_mhz": float(first["cpu MHz"]) if "cpu MHz" in first else None,
        "virtualized": "hypervisor" in first.get("flags", "").split(),
        "scaling_governor": governor,
        "kernel": f"{platform.system()} {platform.release()}",
        "arch": platform.machine(),
        "compiler": tool_version([cc, "--version"]),
        "valgrind": tool_version(["valgrind", "--version"]),
        "python": platform.python_version(),
        "casadi": casadi_version,
    }
