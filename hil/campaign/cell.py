"""One cell of a campaign: a whole testbed run in a child process of its own.

The Dask worker calls ``execute(cell)``: it starts ``python -m hil.campaign.cell``, hands it
the cell as JSON on stdin (the world's text included, so a worker needs no shared file
system) and reads the result, one JSON line, from its stdout. The child runs the testbed in
its main thread (signals, the robots' supervisor) in a scratch folder it removes. At the
cell's wall limit the child gets SIGTERM (the testbed stops its robots and removes its
segments), then SIGKILL after a grace period; robots outlive neither (PR_SET_PDEATHSIG), and
shared-memory segments a killed testbed left (``hil-PID-*``) are removed. Such a cell is
recorded as a ``timeout`` with its seed.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import os
import re
import resource
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hil.reality.spec import IDEAL, SECTIONS, Realism, realism_of
from hil.run.run_dir import remove_segments_of
from hil.run.supervisor import exit_with_parent
from hivemind.command_line import raise_terminated
from hivemind.worldfile import WorldError

GRACE_S = 10.0


@dataclass(frozen=True)
class WorldCase:
    """A world to run on: its file, its family, and how to make it again."""

    path: Path
    family: str
    make: str | None = None  # the command that writes it (generated worlds)


@dataclass(frozen=True)
class Cell:
    """One run of a campaign, all it needs to run anywhere."""

    task: str
    world_name: str
    world_text: str
    family: str
    placement: str
    seed: int
    plan: str = "none"
    faults: list[dict[str, Any]] = field(default_factory=list)
    make: str | None = None  # the command that writes a generated world
    world_path: str | None = None  # where a world file came from on the client
    robots: int = 2
    camera: str = "160x120"
    duration: float = 300.0
    speed: float | None = None  # None: lockstep, as fast as the machine allows
    wall_limit: float = 900.0
    # What runs it: "module:function", called as function(cell, scratch folder) in the
    # cell's own process; a judged task run unless a bench brings its own (its ``params``).
    runner: str = "hil.campaign.cell:task_run"
    params: dict[str, Any] = field(default_factory=dict)
    # The run's realism as data (``realism_data``): its name and every setting; {}: ideal.
    realism: dict[str, Any] = field(default_factory=dict)

    @property
    def key(self) -> str:
        key = (f"{self.task} | {self.world_name} | {self.placement} | {self.plan} | "
               f"seed {self.seed}")
        return key + (f" | realism {self.realism_name}" if self.realism else "")

    @property
    def realism_name(self) -> str:
        return str(self.realism.get("name", IDEAL))

    def as_json(self) -> str:
        return json.dumps(dataclasses.asdict(self))

    @classmethod
    def from_json(cls, text: str) -> Cell:
        return cls(**json.loads(text))


def realism_data(realism: Realism) -> dict[str, Any]:
    """A realism as a cell carries it (JSON, to run anywhere): {} for ideal."""
    if realism.name == IDEAL and realism.is_ideal:
        return {}
    return {"name": realism.name, "settings": realism.settings()}


def realism_of_data(data: dict[str, Any]) -> Realism:
    """The realism a cell carries, made again from its settings."""
    if not data:
        return Realism()
    return Realism(name=str(data["name"]), **{
        section: kind(**data["settings"].get(section, {})) for section, kind in SECTIONS.items()})


def realism_option(name: str) -> str | None:
    """What 'hil run --realism' takes to make this realism again (a preset, PRESET:KNOB, a
    realism file), or None: one no option names (a campaign's own [realism] table)."""
    try:
        realism_of(name)
    except WorldError:
        return None
    return name


def perception_of(summary: Any) -> dict[str, Any]:
    """A run summary's perception against the truth, as a result row keeps it: the rates
    flat (benches and reports read them), the counts and first errors under ``perception``."""
    p = summary.perception
    if p is None:
        return {}
    counts = dataclasses.asdict(p)
    return {"landmark_false_positives_per_100m": counts.pop("landmark_false_positives_per_100m"),
            "landmark_miss_rate": counts.pop("landmark_miss_rate"),
            "false_sightings_per_min": counts.pop("false_sightings_per_min"),
            "perception": counts}


def one_run(task: str, case: WorldCase, robots: int, seed: int, speed: float | None,
            camera: str, runs_root: Path, duration: float, placement: str,
            keep_failed: Path | None = None, faults: list[dict[str, Any]] | None = None,
            realism: Realism | None = None) -> dict[str, Any]:
    """A judged testbed run, in this process; its result as the benches and campaigns
    record it."""
    from hil.run.options import parse_camera_size
    from hil.run.scenario import task_scenario
    from hil.run.testbed import RunConfig, Testbed
    from hil.world.geometry import distance_along_corridors
    scenario = task_scenario(task, str(case.path), robots, seed, duration, placement=placement)
    if faults:
        scenario = dataclasses.replace(scenario, faults=[dict(f) for f in faults])
    # A campaign's runs share the cores already: each draws its own frames.
    config = RunConfig.from_scenario(scenario, render_workers=0, runs_root=runs_root,
                                     camera=parse_camera_size(camera), realism=realism)
    config.speed = speed
    t0 = time.monotonic()
    with Testbed(config) as tb:
        spec = tb.spec
        ball_m = None
        if scenario.task == "find" and spec.objects and spec.robots:
            ball = spec.objects[0]
            ball_m = round(distance_along_corridors(spec, spec.robots[0].landmark,
                                                    (ball.x, ball.y)), 2)
        tb.start()
        summary = tb.run()
    verdict = summary.verdict.asdict() if summary.verdict else {}
    world_file = case.path.name if case.make else str(case.path)  # a generated one is remade
    rerun = f"hil run --world {world_file} " + rerun_options(
        task, placement, seed, camera, robots, duration, speed,
        realism.name if realism is not None else IDEAL)
    if keep_failed is not None and not verdict.get("success"):
        kept = keep_failed / f"{Path(summary.run_dir).name}-seed{seed}"
        shutil.copytree(summary.run_dir, kept, dirs_exist_ok=True)
        shutil.copy(case.path, kept / case.path.name)
        rerun = rerun.replace(f"--world {world_file} ", f"--world {kept / case.path.name} ")
        print(f"  kept the failed run in {kept}", file=sys.stderr)
    times = verdict.get("times", {})
    done = times.get("converge") or times.get("trap") or times.get("all_announced")
    return {"seed": seed, "world": spec.name, "family": case.family,
            "landmarks": len(spec.landmarks), "corridor_m": round(spec.total_length, 1),
            "outcome": verdict.get("outcome"), "success": bool(verdict.get("success")),
            "first_sighting": times.get("first_sighting"),
            "first_in_view": times.get("first_in_view"),
            "converge_or_trap": times.get("converge") or times.get("trap"),
            "total": done if verdict.get("success") else None, "ball_m": ball_m,
            "sim_s": summary.sim_seconds, "wall_s": round(time.monotonic() - t0, 1),
            "deaths": len(summary.deaths), "realism": summary.realism.name,
            **perception_of(summary),
            "rerun": ([f"{case.make} -o {world_file}"] if case.make else []) + [rerun]}


def rerun_options(task: str, placement: str, seed: int, camera: str, robots: int,
                  duration: float, speed: float | None, realism: str = IDEAL) -> str:
    """The 'hil run' options that make a task run again as the campaign made it: the same
    team, length, pace and realism (a run with faults, or with a realism no option names,
    takes ``rerun_scenario`` instead)."""
    from hil.run.options import speed_text

    option = realism_option(realism) if realism != IDEAL else None
    return (f"--task {shlex.quote(task)} --placement {placement} --seed {seed} "
            f"--camera {camera} --robots {robots} --duration {duration:g} "
            f"--speed {speed_text(speed)}"
            + (f" --realism {shlex.quote(option)}" if option else ""))


def needs_scenario(cell: Cell) -> bool:
    """Whether only a scenario file the report writes can rerun ``cell``: its fault plan, or
    a realism no 'hil run' option names."""
    return bool(cell.faults) or bool(cell.realism) and realism_option(cell.realism_name) is None


def planned_rerun(cell: Cell) -> dict[str, Any]:
    """The commands that rerun ``cell`` as planned (``rerun``, and ``rerun_scenario`` where
    a scenario file carries it): what a run of it reports, known before it runs, for a run
    that reports nothing (its child died, or ran out of time)."""
    if needs_scenario(cell):
        return {"rerun_scenario": rerun_name(cell),
                "rerun": [f"hil run {rerun_name(cell)} --camera {cell.camera}"]}
    world = cell.world_path if cell.world_path and not cell.make else f"{cell.world_name}.toml"
    run = f"hil run --world {world} " + rerun_options(
        cell.task, cell.placement, cell.seed, cell.camera, cell.robots, cell.duration,
        cell.speed, cell.realism_name)
    return {"rerun": ([f"{cell.make} -o {world}"] if cell.make else []) + [run]}


def rerun_name(cell: Cell) -> str:
    """The file name of a cell's rerun scenario: its plan, world and seed, as a file can be
    named."""
    words = f"{cell.plan}-{cell.world_name}-{cell.task}-{cell.placement}-seed{cell.seed}"
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", words) + ".toml"


def rerun_scenario(cell: Cell, world: str) -> str:
    """A cell with faults as a scenario file (``hil.run.scenario``) on the world file
    ``world`` (beside it): what 'hil run --task' would make of the cell, and its fault plan,
    which no 'hil run' option carries."""
    from hil.run.options import speed_text
    from hil.run.scenario import task_of

    task, colour = task_of(cell.task)
    lines = [f"# campaign cell: {cell.key}", "[scenario]", f"name = {_toml(cell.key)}",
             f"world = {_toml(world)}", f"robots = {cell.robots}",
             f"duration = {cell.duration:g}", f"seed = {cell.seed}",
             f"speed = {_toml(speed_text(cell.speed))}",
             f"objects = {_toml(task != 'capture')}", f"placement = {_toml(cell.placement)}"]
    if task == "capture":
        lines += ["", "[intruder]", f"colour = {_toml(colour or 'green')}"]
    lines += ["", "[[command]]", "at = 1.0", f"text = {_toml(cell.task)}"]
    for fault in cell.faults:
        lines += ["", "[[fault]]"] + [f"{k} = {_toml(v)}" for k, v in fault.items()
                                      if v is not None]
    lines += ["", "[success]", f"task = {_toml(task)}"]
    if colour is not None:
        lines.append(f"colour = {_toml(colour)}")
    if cell.realism:  # every setting, so the rerun needs no file of the campaign's
        lines += ["", f"[realism]  # {cell.realism_name}"]
        for section, values in cell.realism["settings"].items():
            lines += [f"[realism.{section}]"] + [f"{k} = {_toml(v)}" for k, v in values.items()]
    return "\n".join(lines) + "\n"


def _toml(value: Any) -> str:
    """A TOML value: JSON's strings, numbers, booleans and arrays are TOML's too."""
    return json.dumps(value)


def run_here(cell: Cell) -> dict[str, Any]:
    """The cell's run in this process (the child's side), in a scratch folder it removes."""
    module, _, function = cell.runner.partition(":")
    run = getattr(importlib.import_module(module), function)
    tag = cell.params.get("tag")  # lets a bench find its own runs' leftovers
    with tempfile.TemporaryDirectory(prefix=f"hil-cell-{tag}-" if tag else "hil-cell-") as scratch:
        result: dict[str, Any] = run(cell, Path(scratch))
    return result


def world_file(cell: Cell, root: Path) -> Path:
    """The cell's world, written where its run can read it."""
    name = Path(cell.world_path).name if cell.world_path else f"{cell.world_name}.toml"
    path = root / name
    path.write_text(cell.world_text)
    return path


def task_run(cell: Cell, root: Path) -> dict[str, Any]:
    """A judged run of the cell's task (``one_run``), the campaign's usual cell."""
    path = world_file(cell, root)
    case = WorldCase(path, cell.family, cell.make)
    keep = cell.params.get("keep_failed")
    try:
        result = one_run(cell.task, case, cell.robots, cell.seed, cell.speed, cell.camera,
                         root, cell.duration, cell.placement,
                         Path(keep) if keep else None, faults=cell.faults,
                         realism=realism_of_data(cell.realism))
    except (ValueError, WorldError) as exc:  # a world that cannot host the task
        return {"seed": cell.seed, "world": cell.world_name, "family": cell.family,
                "outcome": "refused", "success": False, "error": str(exc),
                **planned_rerun(cell)}
    if cell.world_path and not cell.make:  # rerun on the user's own file
        result["rerun"] = [r.replace(f"--world {path} ", f"--world {cell.world_path} ")
                           for r in result.get("rerun", [])]
    if needs_scenario(cell):
        result.update(planned_rerun(cell))
    return result


def execute(cell_json: str) -> dict[str, Any]:
    """Run one cell in a child process, within its wall limit (the Dask task)."""
    cell = Cell.from_json(cell_json)
    started = time.monotonic()
    proc = subprocess.Popen([sys.executable, "-m", "hil.campaign.cell"],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True,
                            preexec_fn=exit_with_parent())
    try:
        out, err = proc.communicate(cell_json.encode(), timeout=cell.wall_limit)
    except subprocess.TimeoutExpired:
        out, err = _kill(proc)
        result = {"outcome": "timeout", "success": False,
                  "error": f"still running after {cell.wall_limit:g} s of wall time"}
    except BaseException:  # the worker is stopping: leave nothing behind
        _kill(proc)
        remove_segments_of(proc.pid)
        raise
    else:
        result = _result_of(out, err, proc.returncode)
    remove_segments_of(proc.pid)  # what a testbed killed at its limit could not remove
    result.setdefault("seed", cell.seed)
    result.setdefault("world", cell.world_name)
    result.setdefault("family", cell.family)
    if "rerun" not in result:  # a run that reported nothing: rerun it as planned
        result.update(planned_rerun(cell) if cell.runner == Cell.runner
                      else {"rerun": [cell.make] if cell.make else []})  # a bench's says
    result.setdefault("realism", cell.realism_name)
    result.update({"key": cell.key, "task": cell.task, "placement": cell.placement,
                   "plan": cell.plan, "worker_wall_s": round(time.monotonic() - started, 1),
                   "host": os.uname().nodename})
    return result


def _result_of(out: bytes, err: bytes, code: int) -> dict[str, Any]:
    lines = out.decode(errors="replace").strip().splitlines()
    if code == 0 and lines:
        try:
            parsed: dict[str, Any] = json.loads(lines[-1])
            return parsed
        except json.JSONDecodeError:
            pass
    tail = "\n".join(err.decode(errors="replace").strip().splitlines()[-5:])
    return {"outcome": "error", "success": False, "error": f"exit {code}: {tail}"}


def _kill(proc: subprocess.Popen[bytes]) -> tuple[bytes, bytes]:
    os.killpg(proc.pid, signal.SIGTERM)
    try:
        return proc.communicate(timeout=GRACE_S)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        return proc.communicate()


def cpu_seconds_used() -> float:
    """This process's CPU seconds and those of its finished children (the robots)."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def main() -> int:
    import logging

    logging.basicConfig(level=logging.WARNING)
    cell = Cell.from_json(sys.stdin.read())
    signal.signal(signal.SIGTERM, raise_terminated)  # unwind: the testbed stops its robots
    wall = time.monotonic()
    result = run_here(cell)
    wall = time.monotonic() - wall
    result["cpu_s"] = round(cpu_seconds_used(), 2)
    result["cores_used"] = round(result["cpu_s"] / max(wall, 1e-9), 3)
    print(json.dumps(result), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
