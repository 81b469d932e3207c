"""Messages FastDDS's shared-memory transport dropped because a receiver's port was full.

A receiving participant's port is a ring of descriptors in /dev/shm; a sender that finds it
full drops the message (FastDDS logs that only at its Info level, which release builds
leave out) and a reliable writer resends it after its next heartbeat: the message is
recorded late, not missing. :func:`build` compiles ``shm_refusals.cpp``, a library that,
preloaded into every process of a run (:func:`environment`), counts each sender's pushes
and refusals per receiving port; :func:`read` sums them per receiving process. It relies
on two functions libfastdds 3.2 exports; where they are missing (another FastDDS) or no
C++ compiler is installed, :func:`build` returns None with the reason and the benchmark
reports no count instead of guessing.
"""
from __future__ import annotations

import ctypes
import shutil
import subprocess
import sys
from pathlib import Path

SOURCE = Path(__file__).with_name("shm_refusals.cpp")
LIBRARY = Path(__file__).resolve().parents[1] / "build" / "shm_refusals.so"
FASTDDS = Path(sys.prefix) / "lib" / "libfastdds.so.3.2"
WRAPPED = ("_ZN8eprosima7fastdds4rtps18SharedMemTransport12push_discardERKSt10shared_ptrINS1_16SharedMemManager6"
           "BufferEERKNS1_9Locator_tE",
           "_ZN8eprosima7fastdds4rtps16SharedMemManager4Port8try_pushERKSt10shared_ptrINS2_6BufferEERb")


def build() -> tuple[Path | None, str]:
    """The compiled library (rebuilt when the source is newer), or None and why it cannot be used."""
    compiler = shutil.which("g++")
    if compiler is None:
        return None, "no g++ to build benchmarks/shm_refusals.cpp"
    try:
        fastdds = ctypes.CDLL(str(FASTDDS))
        for name in WRAPPED:
            getattr(fastdds, name)
    except (OSError, AttributeError) as exc:
        return None, f"{FASTDDS.name} does not export what shm_refusals.cpp wraps: {exc}"
    if not LIBRARY.exists() or LIBRARY.stat().st_mtime < SOURCE.stat().st_mtime:
        LIBRARY.parent.mkdir(parents=True, exist_ok=True)
        done = subprocess.run([compiler, "-O2", "-shared", "-fPIC", "-o", str(LIBRARY), str(SOURCE), "-ldl"],
                              capture_output=True, text=True)
        if done.returncode != 0:
            return None, f"building {SOURCE.name} failed: {done.stderr.strip()[-500:]}"
    return LIBRARY, ""


def environment(library: Path, out_dir: Path) -> dict[str, str]:
    """Variables that make every process started with them count into ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    return {"LD_PRELOAD": str(library), "SHM_REFUSALS_DIR": str(out_dir)}


def read(out_dir: Path, names: dict[int, str]) -> dict:
    """``{"pushed": all pushes, "refused": {receiver: pushes its full port refused}}`` from the processes'
    reports in ``out_dir``; ``names`` maps a pid to the process name (receivers not in it keep their port)."""
    owner: dict[int, str] = {}
    sent: list[tuple[int, int, int]] = []
    for report in out_dir.glob("*.txt"):
        pid = int(report.stem)
        for line in report.read_text().splitlines():
            kind, *values = line.split()
            if kind == "own":
                owner[int(values[0])] = names.get(pid, f"pid {pid}")
            elif kind == "port":
                sent.append(tuple(int(v) for v in values))
    refused: dict[str, int] = {}
    for port, _, n in sent:
        receiver = owner.get(port, f"port {port}")
        refused[receiver] = refused.get(receiver, 0) + n
    return {"pushed": sum(p for _, p, _ in sent), "refused": refused}
