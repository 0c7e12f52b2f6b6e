"""The command line's argument parsing: flags, defaults and refused values."""

from master.cli import build_parser


def test_build_fmus_parses_without_names():
    # argparse 3.11 refused nargs="*" with choices and an empty list ("invalid choice: []").
    args = build_parser().parse_args(["build-fmus"])
    assert args.which == []
