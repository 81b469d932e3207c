"""Fault injection under load: record 100 simulated robots for 30 s and count what the bag lost.

:func:`recording_under_load` runs ``swarmgail sim --robots N --arena crowd.json`` (the
simulator, behaviours and aggregator nodes, real time) and, once the sim reports rewards
(every node up, as a user would start recording), ``swarmgail record --duration S`` beside
it in a private ROS domain, then judges the bag by its own
stamps (:func:`swarm_bags.stamps.stamp_report`): stamped odometry and pose messages
missing (goal 0) and recording lag, the bag's log time minus the header stamp (goal
under 0.2 s). It also counts the robots the behaviours node commanded to stand still
for want of a pose (goal 0), and the CPU share (cores) of every process over the
recording, and notes the machine's load average (the machine is shared: the
10-robot run of the same call is the baseline). Where it can (:mod:`shm_refusals`), it
also counts the messages each receiver's full shared-memory port refused (goal 0):
the losses that the reliable protocol repairs late, i.e. the cause of a lag.

Records (module ``faults_load``, benchmark names ``faults.load.*``).
"""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import shm_refusals

from swarm_interface.workspace import ARENA_DIR

ARENA = ARENA_DIR / "crowd.json"
START_TIMEOUT = 90.0
STALE_WARNING = re.compile(r"robot_(\d+): no pose for")
SIM_RUNNING = " | RTF "
"""In ``swarmgail sim``'s status line, printed once rewards flow (every node is up)."""


def _children(pid: int) -> list[int]:
    out = []
    for proc in Path("/proc").iterdir():
        if proc.name.isdigit():
            try:
                fields = (proc / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(proc.name))
    return out


def _cpu_seconds(pid: int) -> float:
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _name(pid: int) -> str:
    try:
        cmd = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    except OSError:
        return str(pid)
    mod = next((c.decode() for c in cmd if c.endswith((b".node", b"_node")) or b"node" in c and b"." in c), None)
    return (mod or "process").split(".")[0]


def _stop(proc: subprocess.Popen, timeout: float = 20.0) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def recording_under_load(*, robots: int = 100, seconds: float = 30.0, domain: int | None = None,
                         workdir: str | Path | None = None, swarmgail: str | Path | None = None) -> dict:
    """Record ``robots`` simulated robots for ``seconds`` of sim time; what the bag lost and how late it logged.

    ``swarmgail`` is the command to run (default: this venv's; another checkout's venv
    gives a before/after comparison in one run); ``domain`` the ROS domain (default: a
    private one).

    Returns ``{"robots", "seconds", "clock" (the bag's), "sim_seconds" (recorded), "expected", "missing",
    "duplicates", "max_lag", "mean_lag" (s),
    "stale_robots" (robots the behaviours node stopped for want of a pose), "cpu" ({process: CPU seconds per
    recorded simulated second, the cores real time needs; the recorder's includes closing the bag}),
    "load_average" (1-minute, at the end), "shm_refused" ({receiving process: messages its full port refused},
    None if they cannot be counted here, "shm_not_counted" then says why), "shm_pushed" (messages pushed in
    all)}``.
    """
    from swarm_bags.reader import read_bag
    from swarm_bags.stamps import stamp_report

    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_DOMAIN_ID=str(domain if domain is not None else 150 + os.getpid() % 80))
    work = Path(workdir) if workdir is not None else Path(tempfile.mkdtemp(prefix="faults-load-"))
    logs, bag_dir = work / f"logs_{robots}", work / f"bag_{robots}"
    swarmgail = [str(swarmgail or Path(sys.executable).with_name("swarmgail"))]
    work.mkdir(parents=True, exist_ok=True)
    library, not_counted = shm_refusals.build()
    refusals = work / f"shm_refusals_{robots}"
    if library is not None:
        env.update(shm_refusals.environment(library, refusals))
    sim_out = work / f"sim_{robots}.out"
    with open(sim_out, "w") as out:
        sim = subprocess.Popen([*swarmgail, "sim", "--robots", str(robots), "--arena", str(ARENA), "--log-dir",
                                str(logs), "--status-period", "5", "--ui-port", "0"], env=env,
                               stdout=out, stderr=subprocess.STDOUT)
    rec = None
    try:
        deadline = time.monotonic() + START_TIMEOUT
        while SIM_RUNNING not in sim_out.read_text(errors="replace"):  # the user starts recording a running sim
            if sim.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"the simulation did not start: {sim_out.read_text(errors='replace')[-2000:]}")
            time.sleep(0.2)
        rec = subprocess.Popen([*swarmgail, "record", "--out", str(bag_dir), "--duration", str(seconds)], env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        deadline = time.monotonic() + START_TIMEOUT
        while not bag_dir.exists():
            if rec.poll() is not None or sim.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"the recording did not start: {rec.stdout.read() if rec.poll() is not None else ''}"
                                   f"{sim_out.read_text(errors='replace')[-2000:] if sim.poll() is not None else ''}")
            time.sleep(0.1)
        pids = {p: _name(p) for p in _children(sim.pid)} | {rec.pid: "recorder"}
        cpu0 = {p: _cpu_seconds(p) for p in pids}
        used = dict.fromkeys(pids, 0.0)
        deadline = time.monotonic() + seconds * 10 + 60
        while rec.poll() is None and time.monotonic() < deadline:
            time.sleep(0.2)
            for p in pids:  # the recorder's last reading before it exits includes all its writing
                now = _cpu_seconds(p)
                if now:
                    used[p] = now - cpu0[p]
        out = rec.communicate(timeout=60)[0]
        if rec.returncode != 0:
            raise RuntimeError(f"swarmgail record failed ({rec.returncode}): {out}")
    finally:
        if rec is not None and rec.poll() is None:
            _stop(rec)
        _stop(sim)
    bag = read_bag(bag_dir)
    report = stamp_report(bag)
    if report.expected == 0:
        raise RuntimeError(f"{bag_dir} holds no stamped robot message: the recorder found no robot topics")
    sim_seconds = (bag.messages[-1].log_time - bag.messages[0].log_time) * 1e-9
    cpu = {pids[p]: round(c / sim_seconds, 3) for p, c in used.items()}
    counted = shm_refusals.read(refusals, {sim.pid: "orchestrator", **pids}) if library is not None else None
    log = logs / "swarm_behaviors.log"
    stale = ({int(m.group(1)) for m in STALE_WARNING.finditer(log.read_text(errors="replace"))}
             if log.exists() else set())
    return {"robots": robots, "seconds": seconds, "clock": bag.session.clock, "sim_seconds": round(sim_seconds, 2),
            "expected": report.expected, "missing": report.missing,
            "duplicates": report.duplicates, "max_lag": report.max_lag, "mean_lag": report.mean_lag,
            "stale_robots": len(stale), "cpu": cpu, "load_average": os.getloadavg()[0],
            "shm_refused": counted and counted["refused"], "shm_pushed": counted and counted["pushed"],
            "shm_not_counted": not_counted or None}


def run(*, quick: bool = False) -> list[dict]:
    seconds = 10.0 if quick else 30.0
    base = recording_under_load(robots=10, seconds=seconds)
    full = recording_under_load(robots=100, seconds=seconds)
    for r in (base, full):
        if r["clock"] != "sim":
            raise RuntimeError(f"the {r['robots']}-robot recording fell back to the wall clock (no /clock in time)")
    params = {"robots": 100, "seconds": seconds, "arena": "crowd", "rate_factor": 1.0,
              "cpu_cores": full["cpu"], "load_average": round(full["load_average"], 2),
              "baseline_load_average": round(base["load_average"], 2)}
    lag_ratio = full["max_lag"] / base["max_lag"] if base["max_lag"] > 0 else None
    return [
        {"benchmark": "faults.load.missing_messages", "params": {**params, "expected": full["expected"]},
         "value": full["missing"], "unit": "stamped odom+pose messages", "baseline": "10 robots, same run",
         "baseline_value": base["missing"], "ratio": None},
        {"benchmark": "faults.load.recording_lag_max", "params": params, "value": full["max_lag"], "unit": "s",
         "baseline": "10 robots, same run", "baseline_value": base["max_lag"], "ratio": lag_ratio},
        {"benchmark": "faults.load.recording_lag_mean", "params": params, "value": full["mean_lag"], "unit": "s",
         "baseline": "10 robots, same run", "baseline_value": base["mean_lag"],
         "ratio": full["mean_lag"] / base["mean_lag"] if base["mean_lag"] > 0 else None},
        {"benchmark": "faults.load.robots_stopped_for_stale_pose", "params": params, "value": full["stale_robots"],
         "unit": "robots", "baseline": "10 robots, same run", "baseline_value": base["stale_robots"], "ratio": None},
        {"benchmark": "faults.load.shm_messages_refused",
         "params": {**params, "by_receiver": full["shm_refused"], "pushed": full["shm_pushed"],
                    **({} if full["shm_refused"] is not None else {"not_counted": full["shm_not_counted"]})},
         "value": None if full["shm_refused"] is None else sum(full["shm_refused"].values()),
         "unit": "messages dropped at full shared-memory ports", "baseline": "10 robots, same run",
         "baseline_value": None if base["shm_refused"] is None else sum(base["shm_refused"].values()), "ratio": None},
    ]


if __name__ == "__main__":
    import argparse
    import json

    parser = argparse.ArgumentParser(description="Record N simulated robots; print what the bag lost.")
    parser.add_argument("--robots", type=int, default=100)
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--domain", type=int, default=None)
    parser.add_argument("--workdir", default=None)
    parser.add_argument("--swarmgail", default=None, help="swarmgail executable (default: this venv's)")
    a = parser.parse_args()
    print(json.dumps(recording_under_load(robots=a.robots, seconds=a.seconds, domain=a.domain, workdir=a.workdir,
                                          swarmgail=a.swarmgail), indent=1))
