"""``lss launch``: run a ROS 2 YAML launch file (the format ``ros2 launch`` reads)."""

from __future__ import annotations

import argparse
import os
import sys

_EPILOG = """\
FILE is a YAML launch file (root key 'launch:'), or PKG FILE: FILE in the package's
share directory's launch/ folder ($(find-pkg-share PKG)/launch/FILE). Arguments
NAME:=VALUE set the file's 'arg's; sigterm_timeout:=S and sigkill_timeout:=S (default 5)
set how long a process may take after SIGINT before SIGTERM, and after SIGTERM before
SIGKILL, at shutdown. Ctrl-C (or SIGTERM) shuts every process down in reverse start order.
Exit status: 0 if every process ended cleanly, 1 if one failed, 2 for a bad launch file."""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "launch",
        help="run a ROS 2 YAML launch file (like ros2 launch)",
        description="Run the nodes of a ROS 2 YAML launch file, supervise them and shut them down on Ctrl-C. "
        "The same files work with 'ros2 launch' on a ROS 2 Jazzy install.",
        usage="lss launch [-h] [--show-args] [--print] (FILE | PKG FILE) [NAME:=VALUE ...]",
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    # REMAINDER, not "+": argparse cannot take options between positionals ("FILE --print a:=v" would be
    # "unrecognized arguments"), so the options after FILE are picked out of the items by _take_options.
    p.add_argument(
        "items", nargs=argparse.REMAINDER, metavar="ITEM", help="FILE or PKG FILE, then NAME:=VALUE launch arguments"
    )
    p.add_argument(
        "--show-args", "-s", action="store_true", help="list the file's arguments with defaults and descriptions"
    )
    p.add_argument(
        "--print",
        "-p",
        dest="print_only",
        action="store_true",
        help="print the resolved command lines instead of running them",
    )
    p.set_defaults(func=run, launch_parser=p)


#: the options that may also come after FILE -> the attribute they set
_LATE_OPTIONS = {"--show-args": "show_args", "-s": "show_args", "--print": "print_only", "-p": "print_only"}


def _take_options(args) -> list:
    """The items without the options written among them (which are set on ``args``)."""
    items = []
    for item in args.items:
        if item in _LATE_OPTIONS:
            setattr(args, _LATE_OPTIONS[item], True)
        elif item in ("-h", "--help"):
            args.launch_parser.print_help()
            raise SystemExit(0)
        elif item.startswith("-") and ":=" not in item:
            args.launch_parser.error(f"unrecognized option: {item}")
        else:
            items.append(item)
    if not items:
        args.launch_parser.error("the following arguments are required: FILE (or PKG FILE)")
    return items


def _split_items(items):
    """(file path, [NAME:=VALUE ...]) from 'FILE args...' or 'PKG FILE args...'."""
    from lss_launch import executables
    from lss_launch.launch_file import LaunchFileError

    first, rest = items[0], list(items[1:])
    if ":=" in first:
        raise LaunchFileError("command line", "FILE", first, "the first argument must be a launch file or a package")
    if os.path.isfile(first) or not rest or ":=" in rest[0]:
        return first, rest
    pkg, name = first, rest.pop(0)
    candidates = executables.share_candidates(pkg)
    if not candidates:
        try:
            executables.find_package_share(pkg)
        except executables.LookupFailed as exc:
            raise LaunchFileError("command line", "PKG", pkg, str(exc)) from None
    tried = []
    for share in candidates:
        path = os.path.join(share, "launch", name)
        tried.append(path)
        if os.path.isfile(path):
            return path, rest
    raise LaunchFileError(
        "command line", "FILE", name, f"no launch file {name!r} in package {pkg!r}; tried " + ", ".join(tried)
    )


def _show_args(lf) -> None:
    args = lf.arguments()
    if not args:
        print("No arguments.")
        return
    print("Arguments (pass arguments as '<name>:=<value>'):")
    seen = set()
    for a in args:
        if a.name in seen:
            continue
        seen.add(a.name)
        print(f"\n    '{a.name}':")
        description = a.description or "no description given"
        if a.choices:
            description += ("" if description.endswith(".") else ".") + f" Valid choices are: {a.choices}"
        for line in description.splitlines():
            print(f"        {line}")
        if a.default is not None:
            print(f"        (default: '{a.default}')")
        if a.conditional:
            print("        (declared under a condition)")


def run(args) -> int:
    from lss_launch import launch_file
    from lss_launch.supervisor import Supervisor

    path, rest = _split_items(_take_options(args))
    lf = launch_file.load(path)
    if args.show_args:
        return _printing(_show_args, lf)
    cli_args = launch_file.parse_cli_arguments(rest)
    result = launch_file.resolve(lf, cli_args)
    unknown = sorted(set(cli_args) - result.declared - {"sigterm_timeout", "sigkill_timeout"})
    for name in unknown:
        print(
            f"[WARNING] [launch]: argument {name!r} is not declared by any arg of the launch file "
            f"(it is still set for $(var {name}))",
            file=sys.stderr,
        )
    if args.print_only:
        return _printing(_print_commands, result)
    return Supervisor(result.processes).run()


def _printing(func, *a) -> int:
    """Run a printing function; a closed stdout (``| head``) is not an error."""
    try:
        func(*a)
        sys.stdout.flush()
    except BrokenPipeError:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 0


def _print_commands(result) -> None:
    for i, p in enumerate(result.processes, start=1):
        extra = [f"{p.kind} {p.package}/{p.executable}" if p.package else p.kind]
        if p.respawn:
            extra.append(f"respawn (delay {p.respawn_delay:g} s)")
        if p.on_exit_shutdown:
            extra.append("on_exit: shutdown")
        print(f"# [{p.label}-{i}] {', '.join(extra)}  ({p.origin})")
        print(p.command_line())
