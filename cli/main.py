"""``underact`` command line: a thin layer over the public API.

Heavy modules (Pinocchio, rich) are imported inside the subcommands, so ``underact --help``
starts fast. Every failure is one line on stderr (one per problem for a hand file), never a
traceback: exit status 2 for bad input and failures underact explains, 3 for an internal
error, 130 for Ctrl-C; nothing is written to stdout then.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
from collections.abc import Sequence
from typing import NoReturn

from underact import __version__
from underact.errors import HandDescriptionError, InvalidArgumentError, UnderactError

EPILOG = """\
HAND is a bundled hand (see `underact hands`), a path to a .urdf, .xacro or MuJoCo MJCF .xml
file, or the name of a URDF in example-robot-data (e.g. allegro_right_hand). SHAPE is
cylinder:diameter=25mm or sphere:diameter=40mm (mm, cm, m, in; no suffix means metres).
"""


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (with a suggestion for a mistyped choice)."""

    def error(self, message: str) -> NoReturn:
        import difflib

        match = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
        if match:
            choices = re.findall(r"'([^']*)'", match[2])
            close = difflib.get_close_matches(match[1], choices, n=2)
            if close:
                message += f"; did you mean {' or '.join(close)}?"
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``underact`` (exposed for documentation and tests)."""
    parser = _Parser(
        prog="underact",
        description="Mechanics of underactuated robot hands: mobility, stability, reachable poses.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"underact {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    p = sub.add_parser("hands", help="list the bundled hands, one line each")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(run=_run, command_module="commands", command_name="hands")

    def hand_args(p: argparse.ArgumentParser) -> None:
        p.add_argument("hand", metavar="HAND", help="bundled hand name or .urdf/.xacro path")
        p.add_argument(
            "--annotations", metavar="FILE", help="sidecar file with underact annotations"
        )
        p.add_argument(
            "--allow-outside-includes",
            action="store_true",
            help="let xacro includes reach outside the hand's folder",
        )
        robot_args(p)
        p.add_argument("--json", action="store_true", help="print one JSON object (SI units)")

    def robot_args(p: argparse.ArgumentParser) -> None:
        p.add_argument(
            "--mimic",
            choices=("rigid", "synergy"),
            help="URDF <mimic> joints: rigid couplings (default) or one elastic synergy input "
            "per leader",
        )
        p.add_argument(
            "--base",
            metavar="LINK",
            help="a hand inside a robot: analyse the sub-tree below LINK, LINK as the palm",
        )

    def object_args(p: argparse.ArgumentParser, *, required: bool = True) -> None:
        p.add_argument(
            "--object", required=required, metavar="SHAPE", help="e.g. cylinder:diameter=25mm"
        )
        p.add_argument(
            "--contact",
            metavar="TYPE[,TYPE...]",
            help="contact type for all pads, or one per pad in pad order: rolling, no-slide "
            "(planar), point, soft-finger (spatial); default rolling (planar) or point (spatial)",
        )
        p.add_argument("--pads", metavar="PAD[,PAD...]", help="pads in contact (default: all)")
        p.add_argument(
            "--bodies",
            choices=("contact", "friction", "ignore"),  # underact.bodies.BODY_MODES
            default="contact",
            help="contact (default): hand bodies and the object do not pass through each other "
            "(finger-finger, finger-palm and object-link contacts are unilateral constraints, "
            "frictionless); friction: as contact, and a body contact does not slide (its "
            "friction cost is judged like the pads', --max-friction); ignore: only the pads "
            "touch",
        )

    p = sub.add_parser("info", help="coordinates, joints, springs, flexures, tendons and pads")
    hand_args(p)
    p.set_defaults(run=_run, command_module="commands", command_name="info")

    p = sub.add_parser(
        "mobility",
        help="Grübler and instantaneous mobility of the hand holding an object",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    hand_args(p)
    object_args(p)
    p.set_defaults(run=_run, command_module="commands", command_name="mobility")

    p = sub.add_parser(
        "report",
        help="equilibrium, stability, sensitivity (C, M, K) and design rules of the initial grasp",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    hand_args(p)
    object_args(p)
    p.add_argument(
        "--squeeze",
        metavar="INPUT",
        help="input change past first contact, the way that closes the hand, in the inputs' "
        "unit (default 2mm for tendons, 0.02rad for angle inputs)",
    )
    p.add_argument(
        "--delta-alpha",
        metavar="D1,D2,...",
        help="tendon length changes from the initial grasp, one per tendon (e.g. 0.5mm,-0.5mm; "
        "positive lengthens): the inputs M is the derivative for",
    )
    p.add_argument(
        "--wrench",
        metavar="FX,FY,TAU",
        help="constant wrench on the object, world axes: fx,fy,tau (planar; N, N, N·m) or "
        "fx,fy,fz,tx,ty,tz (spatial); units N, mN, N*m, mN*m accepted: the inputs C is for",
    )
    p.add_argument(
        "--units",
        choices=("si", "paper"),
        default="si",
        help="si (m, N, rad, N·m) or paper (mm, N, rad, mN·m); JSON is SI unless paper is asked",
    )
    p.add_argument(
        "--no-design-rules",
        action="store_true",
        help="skip the design-rule checks (their squeeze continuation is the slow part)",
    )
    p.add_argument(
        "--verbose",
        action="store_true",
        help="also print the solver's own account of an equilibrium not found",
    )
    p.set_defaults(run=_run, command_module="commands", command_name="report")

    def grasp_args(p: argparse.ArgumentParser) -> None:
        hand_args(p)
        object_args(p)
        p.add_argument(
            "--squeeze",
            metavar="INPUT",
            help="input change past first contact for the initial grasp (2mm for tendons, "
            "0.02rad for angle inputs)",
        )
        p.add_argument(
            "--max-friction",
            type=float,
            metavar="MU",
            help="drop grasps needing a friction coefficient above MU",
        )

    def map_bounds_args(p: argparse.ArgumentParser) -> None:
        p.add_argument(
            "--alpha-range",
            metavar="LO,HI",
            help="bounds on each tendon's change from the initial grasp, in the inputs' unit "
            "(-20mm,20mm; -0.5rad,0.5rad for angle inputs)",
        )
        p.add_argument(
            "--max-nodes",
            type=int,
            default=100_000,
            metavar="N",
            help="stop a map after N grid nodes (100000)",
        )

    p = sub.add_parser(
        "map",
        help="map the reachable object poses by a breadth-first search of tendon inputs",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    grasp_args(p)
    p.add_argument("--step", metavar="INPUT", help="grid step (0.25mm; 0.01rad for angle inputs)")
    map_bounds_args(p)
    p.add_argument("--out", metavar="FILE.npz", help="save the map (versioned, atomic)")
    p.add_argument("--csv", metavar="FILE.csv", help="also export one row per node")
    p.add_argument("--plot", metavar="FILE", help="write the map figure (.png or .svg)")
    p.set_defaults(run=_run, command_module="manifold_commands", command_name="map")

    p = sub.add_parser(
        "follow",
        help="follow a piecewise-linear tendon path from the initial grasp (paper Fig. 13)",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    grasp_args(p)
    p.add_argument(
        "--path",
        required=True,
        metavar='"A1,A2; B1,B2; ..."',
        help="tendon changes from the initial grasp at each waypoint (mm unless suffixed)",
    )
    p.add_argument(
        "--step", metavar="INPUT", help="continuation step (0.1mm; 0.005rad for angle inputs)"
    )
    p.add_argument("--map", metavar="MAPFILE", help="draw the path on this map (with --plot)")
    p.add_argument("--plot", metavar="FILE", help="write the path figure (.png or .svg)")
    p.set_defaults(run=_run, command_module="manifold_commands", command_name="follow")

    p = sub.add_parser(
        "sweep",
        help="a design study on Dask: report and map each variant of a hand, one row each",
        epilog=EPILOG
        + """
NAME is object.diameter, squeeze, or ELEMENT.NAME.ATTRIBUTE of an annotation, e.g.
spring.f1_proximal.stiffness, pulley.f1_tendon.f1_distal.radius, flexure.f1_distal.length;
a * in a name applies the value to every match (spring.f*_proximal.stiffness); or xacro.ARG,
an argument declared by a <xacro:arg> of a hand given as its .xacro. Values take units.
""",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    grasp_args(p)
    p.add_argument(
        "--vary",
        required=True,
        action="append",
        metavar="NAME=LO:HI:N",
        help="a varied parameter: N values from LO to HI (NAME=LO:HI with --samples); repeat",
    )
    p.add_argument(
        "--samples", type=int, metavar="N", help="N Latin-hypercube designs instead of the grid"
    )
    p.add_argument("--seed", type=int, metavar="S", help="seed of the Latin hypercube (0)")
    p.add_argument(
        "--map-step",
        metavar="INPUT",
        help="map grid step, in the inputs' unit (0.5mm; 0.01rad for angle inputs)",
    )
    map_bounds_args(p)
    p.add_argument("--workers", type=int, metavar="N", help="local worker processes (one per core)")
    p.add_argument(
        "--scheduler", metavar="tcp://HOST:PORT", help="submit to this Dask scheduler instead"
    )
    p.add_argument(
        "--out",
        required=True,
        metavar="FILE.parquet|FILE.csv",
        help="the rows (resumable: designs already in it are skipped)",
    )
    p.add_argument("--plot", metavar="FILE", help="a metric against the varied parameters")
    p.add_argument("--plot-metric", metavar="COLUMN", help="the metric to draw (workspace_area)")
    p.add_argument(
        "--plot-axes", metavar="NAME[,NAME]", help="the one or two parameters to draw against"
    )
    p.set_defaults(run=_run, command_module="sweep_commands", command_name="sweep")

    p = sub.add_parser("plot", help="draw a saved map (paper Fig. 12)")
    p.add_argument("mapfile", metavar="MAPFILE", help="a map written by `underact map --out`")
    p.add_argument("--out", metavar="FILE", help="figure file (.png or .svg; default MAPFILE.png)")
    p.set_defaults(run=_run, command_module="manifold_commands", command_name="plot")

    p = sub.add_parser(
        "init",
        help="write a sidecar for a hand: pads, object_xyz and (plain URDF) assumed actuation",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    hand_args(p)
    p.add_argument("--object", required=True, metavar="SHAPE", help="e.g. cylinder:diameter=25mm")
    p.add_argument(
        "--out",
        metavar="FILE.xml",
        help="the sidecar to write (default: ROBOT.underact.xml in the current folder)",
    )
    p.add_argument(
        "--pads",
        metavar="LINK[,LINK...]",
        help="fingertip links to put pads on (default: every leaf link with a primitive)",
    )
    p.add_argument(
        "--no-check",
        action="store_true",
        help="do not try the sidecar (the initial grasp at the default squeeze)",
    )
    p.set_defaults(run=_run, command_module="init_commands", command_name="init")

    p = sub.add_parser("view", help="meshcat view of a hand's grasp or of a saved map")
    p.add_argument("target", metavar="HAND|MAPFILE", help="a hand (as elsewhere) or a .npz map")
    object_args(p, required=False)
    p.add_argument("--annotations", metavar="FILE", help="sidecar annotations, for a hand")
    p.add_argument("--allow-outside-includes", action="store_true", help=argparse.SUPPRESS)
    robot_args(p)
    p.add_argument(
        "--squeeze", metavar="INPUT", help="initial squeeze (2mm; 0.02rad for angle inputs)"
    )
    p.add_argument("--path", metavar='"A1,A2; ..."', help="animate this tendon path (mm)")
    p.add_argument("--html", metavar="FILE", help="write a self-contained page instead of serving")
    p.set_defaults(run=_run, command_module="manifold_commands", command_name="view")
    return parser


#: The flag of each library parameter, so that an error raised in the library names what the
#: user typed.
FLAG_OF_PARAMETER = {
    "squeeze": "--squeeze",
    "delta_alpha": "--delta-alpha",
    "wrench": "--wrench",
    "contacts": "--contact",
    "pads": "--pads",
    "mimic": "--mimic",
    "base": "--base",
    "object": "--object",
    "step": "--step",
    "alpha_range": "--alpha-range",
    "max_nodes": "--max-nodes",
    "max_friction": "--max-friction",
    "waypoints": "--path",
    "units": "--units",
    "tips": "--pads",
    # underact.sweeping
    "vary": "--vary",
    "samples": "--samples",
    "workers": "--workers",
    "scheduler": "--scheduler",
    "map_step": "--map-step",
    "metric": "--plot-metric",
    "axes": "--plot-axes",
    "out": "--out",
}

#: Flags whose value may start with ``-`` (a negative length): ``--delta-alpha -0.5mm,0.5mm``
#: is read as ``--delta-alpha=-0.5mm,0.5mm``, not as an unknown option.
SIGNED_FLAGS = ("--delta-alpha", "--wrench", "--alpha-range", "--path")

_NEGATIVE_VALUE = re.compile(r"^-(\d|\.\d)")


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status.

    0: done. 2: bad input or a failure underact explains (one line per problem on stderr,
    nothing on stdout). 3: an internal error (one line; ``UNDERACT_DEBUG=1`` shows the
    traceback). 130: interrupted (Ctrl-C); every output is written atomically, so nothing
    half-written is left.
    """
    parser = build_parser()
    args = parser.parse_args(_join_signed_values(sys.argv[1:] if argv is None else list(argv)))
    try:
        return int(args.run(args))
    except KeyboardInterrupt:
        _error("interrupted; nothing written", prefix="underact: ")
        return 130
    except HandDescriptionError as exc:
        for problem in exc.problems:
            _error(str(problem))
        return 2
    except InvalidArgumentError as exc:
        flag = FLAG_OF_PARAMETER.get(exc.parameter or "")
        _error(exc.for_flag(flag) if flag else str(exc))
        return 2
    except UnderactError as exc:
        _error(str(exc))
        return 2
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        _error(f"{where}{exc.strerror or exc}")
        return 2
    except MemoryError:
        _error("out of memory; try a smaller --max-nodes or a coarser --step")
        return 2
    except Exception as exc:
        if os.environ.get("UNDERACT_DEBUG"):
            raise
        _error(
            f"internal error ({type(exc).__name__}: {exc}); this is a bug in underact, please "
            "report it with the command you ran (UNDERACT_DEBUG=1 shows the traceback)",
            prefix="underact: ",
        )
        return 3


def _error(message: str, *, prefix: str = "underact: error: ") -> None:
    """One line on stderr: newlines folded, control characters shown as escapes."""
    from underact.cli._common import printable

    line = " ".join(part.strip() for part in message.splitlines() if part.strip())
    print(prefix + printable(line), file=sys.stderr)


def _join_signed_values(argv: list[str]) -> list[str]:
    """``--delta-alpha -0.5mm,0.5mm`` → ``--delta-alpha=-0.5mm,0.5mm`` (see SIGNED_FLAGS)."""
    out: list[str] = []
    k = 0
    while k < len(argv):
        if argv[k] in SIGNED_FLAGS and k + 1 < len(argv) and _NEGATIVE_VALUE.match(argv[k + 1]):
            out.append(f"{argv[k]}={argv[k + 1]}")
            k += 2
        else:
            out.append(argv[k])
            k += 1
    return out


def _run(args: argparse.Namespace) -> int:
    """Import the subcommand's module only now (heavy backends stay out of start-up)."""
    from importlib import import_module

    module = import_module(f"underact.cli.{args.command_module}")
    return int(getattr(module, args.command_name)(args))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
