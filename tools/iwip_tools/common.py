"""Shared plumbing of the CAN tools: python-can's standard bus arguments, the
project's DBC, and one-line errors with exit status 2.

Every tool takes python-can's own bus options (`can.cli.add_bus_arguments`:
-i/--interface, -c/--channel, -b/--bitrate, --bus-kwargs, filters). Where
none is given, python-can's configuration (~/.canrc, can.ini, CAN_INTERFACE /
CAN_CHANNEL / CAN_BITRATE environment variables) decides, and where that is
silent too the default is socketcan on vcan0.
"""
from __future__ import annotations

import argparse
import logging
import os
import sys

import can
import can.cli

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
DBC_PATH = os.path.join(ROOT, "firmware", "protocol", "iwip.dbc")
DEFAULT_INTERFACE = "socketcan"
DEFAULT_CHANNEL = "vcan0"
TE = 0.005  # control period [s]; SYNC counter k <-> t = k * TE

EXIT_USAGE = 2


class ToolError(Exception):
    """An error that ends a tool with one line on stderr and exit status 2."""


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors: a usage error raises ToolError (exit 2 via
    run_main) instead of printing the whole usage block."""

    def error(self, message):
        raise ToolError(f"{' '.join(message.split())} (see '{self.prog} --help')")


def fail(prog: str, msg: str, code: int = EXIT_USAGE) -> int:
    print(f"{prog}: {msg}", file=sys.stderr)
    return code


def add_bus_arguments(parser: argparse.ArgumentParser, filter_arg: bool = False) -> None:
    can.cli.add_bus_arguments(parser, filter_arg=filter_arg,
                              group_title="bus arguments (python-can; default socketcan on vcan0)")


def _config_has(key: str) -> bool:
    try:
        return key in can.util.load_config()
    except Exception:  # noqa: BLE001 - a broken config file is python-can's to report
        return False


def open_bus(ns: argparse.Namespace, **kwargs) -> can.BusABC:
    """Create the bus from the parsed standard arguments; raise ToolError with a
    one-line explanation on failure (unknown interface, missing channel ...)."""
    if not hasattr(ns, "interface") and not _config_has("interface"):
        ns.interface = DEFAULT_INTERFACE
    if not hasattr(ns, "channel") and not _config_has("channel"):
        ns.channel = DEFAULT_CHANNEL
    try:
        return can.cli.create_bus_from_namespace(ns, **kwargs)
    except (argparse.ArgumentError, can.CanError, OSError, ValueError, ImportError,
            NotImplementedError) as e:
        cause = e.__cause__ if isinstance(e, argparse.ArgumentError) and e.__cause__ else e
        iface = getattr(ns, "interface", "?")
        chan = getattr(ns, "channel", "?")
        text = " ".join(str(cause).split()) or type(cause).__name__
        if isinstance(cause, OSError) and cause.errno == 97:
            text += " (this kernel has no SocketCAN: run the tool inside 'tools/vcan run -- ...')"
        elif isinstance(cause, OSError) and cause.errno == 19:
            text += " (no such interface: create it, e.g. 'tools/vcan up')"
        raise ToolError(f"cannot open {iface} channel {chan!s}: {text}") from None


def announce_ready(prog: str, bus: can.BusABC) -> None:
    """The one line a tool prints on stderr once it is on the bus (also with
    --quiet): '<prog>: ready on <channel>'.  Whoever starts it waits for this line
    instead of sleeping (python-can and cantools import in seconds under the
    guest's emulation)."""
    print(f"{prog}: ready on {bus.channel_info}", file=sys.stderr, flush=True)


def load_dbc():
    import cantools

    try:
        return cantools.database.load_file(DBC_PATH)
    except Exception as e:  # noqa: BLE001
        raise ToolError(f"{DBC_PATH}: cannot load the DBC: {e}") from None


def run_main(prog: str, fn, argv=None) -> int:
    """Run fn(argv) and turn ToolError / KeyboardInterrupt into exit codes.
    python-can's own log records (a send that failed, a bus that would not open)
    are not printed: the same failure reaches us as an exception, and we print it
    once, in one line (issue 14: two lines per failure)."""
    can_log = logging.getLogger("can")
    if not can_log.handlers:
        can_log.addHandler(logging.NullHandler())
        can_log.propagate = False
    try:
        return fn(argv)
    except ToolError as e:
        return fail(prog, str(e))
    except KeyboardInterrupt:
        return 130
