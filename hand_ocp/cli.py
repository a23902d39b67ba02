"""``hand-ocp`` command line. The only module that parses arguments or prints."""

from __future__ import annotations

import argparse
import sys
import time


class UserError(Exception):
    """An error in the user's input: printed as one line, exit code 2."""


def _hand(args):
    from hand_ocp import Hand

    side = getattr(args, "side", "right")
    if getattr(args, "upper_limb", False):
        hl = None if args.hand_length is None else args.hand_length / 1000.0
        return Hand.upper_limb(side=side, hand_length=hl)
    if getattr(args, "hand_length", None) is not None:
        return Hand.from_hand_length(args.hand_length / 1000.0, side=side)
    return Hand.default(side=side)


def cmd_model(args):
    from hand_ocp import urdf

    hand = _hand(args)
    path = urdf.write_urdf(hand.urdf_text, args.out)
    print(f"wrote {path}: {hand.description}, {hand.nq} DoF")


def cmd_info(args):
    import casadi
    import pinocchio

    from hand_ocp import __version__, demo, symbolic

    print(f"hand_ocp {__version__}; pinocchio {pinocchio.__version__}; casadi {casadi.__version__}")
    print(f"symbolic backend: {symbolic.backend_name()}")
    hand = _hand(args)
    print(f"model: {hand.description}, {hand.nq} DoF, URDF {hand.urdf_path}")
    start = time.monotonic()
    f = hand.inverse_dynamics_fun()  # builds (or loads) the symbolic Functions
    print(f"symbolic functions ready in {time.monotonic() - start:.1f} s: {f.name()} with {f.n_instructions()} instructions")
    print(demo.format_dof_table(hand))


def cmd_demo(args):
    from hand_ocp import Hand, demo

    start = time.monotonic()
    demo.run(Hand.default(), args.out)
    print(f"demo finished in {time.monotonic() - start:.1f} s; outputs in {args.out}")


def build_parser():
    parser = argparse.ArgumentParser(prog="hand-ocp", description="Human-hand neuromusculoskeletal estimation (Pinocchio + CasADi).")
    sub = parser.add_subparsers(dest="command", required=True)

    def model_options(p):
        p.add_argument("--hand-length", type=float, metavar="MM", help="hand length in millimetres (Buchholz et al. 1992 scaling)")
        p.add_argument("--side", choices=("right", "left"), default="right")
        p.add_argument("--upper-limb", action="store_true", help="33-DoF upper-limb variant")

    p = sub.add_parser("demo", help="run the skeletal-dynamics demo on the default hand and write plots")
    p.add_argument("--out", default="demo_output", help="output directory")
    p.set_defaults(func=cmd_demo)
    p = sub.add_parser("model", help="write a hand URDF")
    model_options(p)
    p.add_argument("--out", required=True, help="output .urdf file")
    p.set_defaults(func=cmd_model)
    p = sub.add_parser("info", help="print versions, the symbolic backend and the DoF table")
    model_options(p)
    p.set_defaults(func=cmd_info)
    return parser


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        args.func(args)
    except (UserError, ValueError, OSError) as exc:
        print(f"hand-ocp: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())


def console():
    """Entry point of the ``hand-ocp`` script."""
    sys.exit(main())
