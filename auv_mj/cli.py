"""The ``auv-mj`` command line (also ``python -m auv_mj``).

Exit codes: 0 success, 1 a failed check, 2 bad input. User errors print one line on
stderr and no traceback. This module is the only place that calls ``sys.exit``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from auv_mj import __version__

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # argparse's default exit code is also 2
        self.print_usage(sys.stderr)
        print(f"{self.prog}: error: {message}", file=sys.stderr)
        raise SystemExit(EXIT_BAD_INPUT)


def _build_model(args: argparse.Namespace) -> int:
    from auv_mj import paths
    from auv_mj.mjcf.build import generated_files, write_model
    from auv_mj.params import default_params, load_params

    params = load_params(args.params) if args.params else default_params()
    out = Path(args.out) if args.out else paths.vehicle_dir()
    if args.check:
        stale = []
        for rel, content in generated_files(params).items():
            target = out / rel
            if not target.is_file() or target.read_bytes() != content:
                stale.append(str(target))
        if stale:
            print(
                f"stale model files ({len(stale)}), run `auv-mj build-model`: {stale[0]}"
                + (f" and {len(stale) - 1} more" if len(stale) > 1 else ""),
                file=sys.stderr,
            )
            return EXIT_FAILED
        print(f"model files in {out} are up to date")
        return EXIT_OK
    written = write_model(out, params)
    print(f"wrote {len(written)} files to {out}")
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="auv-mj", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"auv_mj {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    p = sub.add_parser("build-model", help="regenerate (or --check) the committed MJCF and meshes")
    p.add_argument("--check", action="store_true", help="only check that the files are up to date")
    p.add_argument("--params", help="vehicle parameter file (default: models/auv/params.toml)")
    p.add_argument("--out", help="output folder (default: models/auv)")
    p.set_defaults(func=_build_model)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit code."""
    from auv_mj.params import ParamsError

    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ParamsError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


def _entry() -> None:
    sys.exit(main())
