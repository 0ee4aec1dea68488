"""``hil world``: check, draw and generate world files."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from hil.run.options import load_checked_world, png_file, writable_file
from hil.world.generate import FAMILIES, MAX_LANDMARKS, MIN_LANDMARKS
from hivemind.command_line import CommandError, count, number
from hivemind.exit_codes import ExitCode
from hivemind.worldfile import WorldSpec


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser("world", help="check, draw or generate world files",
                                   description="World description files (worlds/*.toml).")
    sub = parser.add_subparsers(dest="world_command", metavar="ACTION")

    check = sub.add_parser("check", help="validate a world file and summarise it",
                           description="Validate FILE; print a summary, or every problem "
                                       "with its line and exit 2.")
    check.add_argument("file", help="world file (TOML)")
    check.set_defaults(func=_check)

    render = sub.add_parser("render", help="draw a top-down map as PNG",
                            description="Draw FILE's map (walls, landmarks, objects, robot "
                                        "starts) with north up.")
    render.add_argument("file", help="world file (TOML)")
    render.add_argument("--png", required=True, type=png_file, help="output PNG path")
    render.set_defaults(func=_render)

    gen = sub.add_parser(
        "generate", help="write a generated world (office grid, loop, comb, L, U, random)",
        description="Generate a world file. 'office' with --rows/--cols is the classic grid; "
                    "with --landmarks every family (office, loop, comb, L, U, random) grows a "
                    "floor of about that many landmarks from --seed, with its own corridor "
                    "widths, floor and wall colours, exit, ball and robot starts. Every "
                    "generated world passes 'hil world check'.")
    gen.add_argument("kind", choices=["office", *FAMILIES[1:]], help="the family of floor")
    gen.add_argument("--landmarks", type=count(MIN_LANDMARKS, MAX_LANDMARKS, "--landmarks"),
                     default=None,
                     help=f"about this many landmarks ({MIN_LANDMARKS}-{MAX_LANDMARKS}); "
                          "default: the office grid of --rows x --cols, or 12")
    gen.add_argument("--seed", type=int, default=0, help="seed of every choice (default 0)")
    gen.add_argument("--rows", type=count(1, 20, "--rows"), default=3,
                     help="office grid rows, 1 to 20 (default 3)")
    gen.add_argument("--cols", type=count(1, 20, "--cols"), default=4,
                     help="office grid columns, 1 to 20 (default 4)")
    gen.add_argument("--spacing", type=number("--spacing", above=0), default=5.0,
                     help="office grid: metres between landmarks (default 5)")
    gen.add_argument("--robots", type=count(0, 8, "--robots"), default=2,
                     help="robot start poses to include, 0 to 8 (default 2)")
    gen.add_argument("-o", "--output", type=writable_file, help="output file (default: stdout)")
    gen.set_defaults(func=_generate)
    parser.set_defaults(func=lambda args: parser.print_help() or ExitCode.BAD_INPUT)


def summary(spec: WorldSpec) -> str:
    xmin, ymin, xmax, ymax = spec.extent
    degree = {name: len(spec.neighbours(name)) for name in spec.landmarks}
    lines = [
        f"{spec.source}: ok",
        f"  name:       {spec.name}" + (f" -- {spec.description}" if spec.description else ""),
        f"  landmarks:  {len(spec.landmarks)}: " + ", ".join(
            f"{n}({degree[n]})" for n in spec.landmarks),
        f"  corridors:  {len(spec.corridors)}, total length {spec.total_length:.1f} m",
        f"  extent:     {xmax - xmin:.1f} m (x, east-west) x {ymax - ymin:.1f} m (y, north-south)",
        f"  exit:       {spec.exit or '-'}",
        "  objects:    " + (", ".join(f"{o.colour} ball at ({o.x:.2f}, {o.y:.2f})"
                                      for o in spec.objects) or "-"),
        "  robots:     " + (", ".join(f"{r.robot_id}@{r.landmark} heading {r.heading_deg:g}"
                                      for r in spec.robots) or "-"),
    ]
    dead_ends = [n for n, d in degree.items() if d == 1]
    if dead_ends:
        lines.append(f"  dead ends:  {', '.join(dead_ends)}")
    lines.append("  tasks:      " + "; ".join(hostable(spec)))
    return "\n".join(lines)


def hostable(spec: WorldSpec) -> list[str]:
    """What the team can be told to do here, and what keeps it from the rest."""
    from hil.run.scenario import task_problems

    colours = sorted({o.colour for o in spec.objects})
    out = [f"find {' / '.join(colours)}" if colours else
           "find (no ball: with --placement random only)"]
    problems = task_problems(spec, "capture", None, False)
    out.append(f"sentry (the intruder runs for {spec.exit})" if not problems else
               "no sentry: " + problems[0].split(": ", 2)[-1])
    out.append("announce")
    return out


def _check(args: argparse.Namespace) -> int:
    print(summary(load_checked_world(args.file)))
    return 0


def _render(args: argparse.Namespace) -> int:
    from hil.view.map_png import render_map

    out = render_map(load_checked_world(args.file), args.png)
    print(f"wrote {out}")
    return 0


def _generate(args: argparse.Namespace) -> int:
    from hil.world.generate import floor_toml, grow, office_grid_toml
    from hivemind.worldfile import parse_world

    try:
        if args.kind == "office" and args.landmarks is None:
            text = office_grid_toml(args.rows, args.cols, args.spacing, robots=args.robots)
        else:
            text = floor_toml(grow(args.kind, args.landmarks or 12, args.seed),
                              robots=args.robots)
    except ValueError as exc:  # a grid too small, spacing under the corridor width
        raise CommandError(str(exc)) from None
    parse_world(text, "<generated>")  # the generator must produce valid worlds
    if args.output:
        Path(args.output).write_text(text)
        print(f"wrote {args.output}", file=sys.stderr)
    else:
        sys.stdout.write(text)
    return 0
