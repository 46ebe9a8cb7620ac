"""YADE test helpers: tiny explicit physics scenes, in-process YADE runs, and the network and process checks of
the YADE command-line tests. YADE is imported only when asked."""
from __future__ import annotations

import os
from pathlib import Path

from reference.packing import explicit_packing
from reference.scenes.schema import resolve


def yade_or_none():
    """The yade module in module mode, or None when YADE is not installed."""
    from yade_scenes.yadeimport import YadeNotFound, import_yade
    try:
        return import_yade(1)
    except (YadeNotFound, ImportError):
        return None


def tiny_scene(pos, radius, vel=None, width=1.0, gravity=0.0, dt=1e-6, steps=1000, sample_every=1,
                   snapshot_every=None, contact=None, walls=None, options=None, name="explicit") -> dict:
    """A resolved physics-test scene with an explicit particle list, no gravity and a tiny time step by default;
    pos/vel (N, 2) cm, cm/s; radius (N,) cm. (:func:`tests.support.scenes.explicit_scene` keeps the schema's
    defaults instead.)"""
    raw = {"name": name, "box": {"width": width, "n": len(radius)},
           "particles": {"radii": "explicit", "pos": [list(map(float, p)) for p in pos],
                         "radius": [float(a) for a in radius],
                         "vel": [list(map(float, v)) for v in vel] if vel is not None else []},
           "packing": {"as_given": "a test's initial condition"},
           "gravity": gravity,
           "run": {"dt": dt, "steps": steps, "sample_every": sample_every,
                   "snapshot_every": snapshot_every or sample_every}}
    if contact:
        raw["contact"] = contact
    if walls:
        raw["walls"] = walls
    if options:
        raw["options"] = options
    return resolve(raw)


def falling_disc_scene(v0=20.0, a=0.1, dt=1e-6, steps=None, gn=0.0, kn=2e6, mu=0.2, **kw) -> dict:
    """One disc of radius a falling onto the bottom wall at speed v0 (no gravity), starting 20 steps away."""
    y0 = a + 20 * v0 * dt
    if steps is None:
        m = 0.5 * 3.141592653589793 * a * a
        t_c = 2.9432752 * (5 * m * v0 ** 2 / (4 * kn)) ** 0.4 / v0
        steps = int(1.6 * t_c / dt) + 40
    contact = {"bottom": {"kn": kn, "gn": gn, "mu": mu}}
    return tiny_scene([[0.5, y0]], [a], [[0.0, -v0]], dt=dt, steps=steps, contact=contact, name="impact", **kw)


def run_in_process(yade, scene: dict, law: str, out_dir, packing=None) -> tuple[dict, dict]:
    """Run ``scene`` with ``law`` here (no child process); returns (meta, series) of the complete run."""
    from reference.outputs import load_run
    from yade_scenes.simulate import run_simulation
    run_simulation(yade, scene, packing or explicit_packing(scene), law, out_dir)
    return load_run(out_dir)


def listening_inodes() -> dict[int, str]:
    """Socket inode -> local address for every TCP socket in LISTEN state (IPv4 and IPv6)."""
    out = {}
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            f = line.split()
            if len(f) > 9 and f[3] == "0A":
                out[int(f[9])] = f"{table}:{f[1]}"
    return out


def descendants(pid: int) -> list[int]:
    """Process ids of all descendants of ``pid`` (from /proc/*/stat)."""
    parent = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            parent[int(entry)] = int(stat.rsplit(")", 1)[1].split()[1])
    found, frontier = [], [pid]
    while frontier:
        p = frontier.pop()
        kids = [c for c, pp in parent.items() if pp == p]
        found += kids
        frontier += kids
    return found


def socket_inodes(pid: int) -> set[int]:
    """Inodes of the sockets that process ``pid`` holds open."""
    inodes = set()
    try:
        for fd in os.listdir(f"/proc/{pid}/fd"):
            try:
                target = os.readlink(f"/proc/{pid}/fd/{fd}")
            except OSError:
                continue
            if target.startswith("socket:["):
                inodes.add(int(target[8:-1]))
    except OSError:
        pass
    return inodes


def has_yade_loaded(pid: int) -> bool:
    """True when process ``pid`` has YADE's shared libraries mapped."""
    try:
        return "yade" in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


def watch_for_listeners(proc, interval: float = 0.05) -> tuple[list[str], int]:
    """Poll until ``proc`` (a Popen) exits: returns (listening sockets in this network namespace held by proc
    or its descendants, number of polls that saw a descendant with YADE loaded)."""
    import time
    leaks, saw_yade = [], 0
    while proc.poll() is None:
        listening = listening_inodes()
        for pid in [proc.pid] + descendants(proc.pid):
            leaks += [listening[i] for i in socket_inodes(pid) & set(listening)]
            saw_yade += has_yade_loaded(pid)
        time.sleep(interval)
    return sorted(set(leaks)), saw_yade
