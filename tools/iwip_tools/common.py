"""Shared plumbing of the CAN tools: python-can's standard bus arguments, the
project's DBC, and one-line errors: exit status 2 for a usage error or bad
input (ToolError), 3 for a bus that is unavailable or fails (BusError: cannot
open, send or receive). docs/exit-status.md has every tool's statuses.

Every tool takes python-can's own bus options (`can.cli.add_bus_arguments`:
-i/--interface, -c/--channel, -b/--bitrate, --bus-kwargs, filters). Where
none is given, python-can's configuration (~/.canrc, can.ini, CAN_INTERFACE /
CAN_CHANNEL / CAN_BITRATE environment variables) decides, and where that is
silent too the default is socketcan on vcan0.

Output, the same in every tool: results on stdout (print); on stderr (print)
the one error line '<prog>: <what>' before a non-zero exit, the 'ready on'
line, and warnings as '<prog>: warning: <what>'. The logging module carries
only optional diagnostics (-v/--verbose: logger 'iwip_tools.<tool>', lines
'<prog>: ...'); python-can's own log records are silenced (run_main), as
its failures reach the tool as exceptions and are printed once.

The DBC (firmware/protocol/iwip.dbc, the one source of the protocol's ids,
periods and scales): --dbc FILE on every tool that reads it, else $IWIP_DBC,
else the copy installed with the package (iwip_tools/data/iwip.dbc, put
there by tools/setup.py when the wheel is built), else the repository's own
(in-tree or editable use). TE, the control period, is the SYNC message's
cycle time in that DBC.
"""
from __future__ import annotations

import argparse
import logging
import os
import sys
from typing import Any

import can
import can.cli

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
REPO_DBC = os.path.join(ROOT, "firmware", "protocol", "iwip.dbc")
DEFAULT_INTERFACE = "socketcan"
DEFAULT_CHANNEL = "vcan0"


def packaged_dbc() -> str | None:
    """The DBC installed with the package (a wheel's iwip_tools/data/iwip.dbc), or None."""
    from importlib import resources

    try:
        res = resources.files("iwip_tools").joinpath("data", "iwip.dbc")
    except (ImportError, TypeError):
        return None
    return str(res) if res.is_file() else None


def default_dbc() -> str:
    """$IWIP_DBC, else the packaged DBC, else the repository's."""
    return os.environ.get("IWIP_DBC") or packaged_dbc() or REPO_DBC


DBC_PATH = default_dbc()
TE: float  # control period [s] (SYNC's cycle time in the DBC); SYNC counter k <-> t = k * TE


def __getattr__(name: str) -> Any:
    # TE is read from the DBC on first use (cantools takes seconds to import in the guest)
    if name == "TE":
        from . import protocol

        return protocol.period_s(protocol.SYNC)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

EXIT_USAGE = 2   # usage error, bad value or input file
EXIT_BUS = 3     # the CAN bus: cannot be opened, a send or a receive failed
EXIT_IO = 3      # an output file that cannot be written (the same status as the C tools')


class ToolError(Exception):
    """An error that ends a tool with one line on stderr and exit status
    `status` (2: a usage error or bad input)."""

    status = EXIT_USAGE


class BusError(ToolError):
    """The bus is unavailable or failed (open, send, receive): one line, exit 3."""

    status = EXIT_BUS


def bus_error(what: str, e: BaseException) -> BusError:
    """BusError('<what>: <python-can's message on one line>')."""
    return BusError(f"{what}: {' '.join(str(e).split()) or type(e).__name__}")


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors: a usage error raises ToolError (exit 2 via
    run_main) instead of printing the whole usage block. Every tool built on it
    reads the DBC and so takes --dbc FILE (dbc=False: no such option), applied
    (use_dbc) as the arguments are parsed."""

    def __init__(self, *args: Any, dbc: bool = True, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        if dbc:
            add_dbc_argument(self)

    def parse_known_args(self, args: Any = None, namespace: Any = None) -> Any:
        ns, rest = super().parse_known_args(args, namespace)
        use_dbc(getattr(ns, "dbc", None))
        return ns, rest

    def error(self, message: str) -> Any:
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
    """Create the bus from the parsed standard arguments. A bus that cannot be
    opened (no SocketCAN, no such channel, a driver that cannot be loaded)
    raises BusError (exit 3); an interface name python-can does not know (from
    a configuration file or CAN_INTERFACE: -i is checked by argparse) or a bad
    value raises ToolError (exit 2). One line either way."""
    if not hasattr(ns, "interface") and not _config_has("interface"):
        ns.interface = DEFAULT_INTERFACE
    if not hasattr(ns, "channel") and not _config_has("channel"):
        ns.channel = DEFAULT_CHANNEL
    try:
        bus = can.cli.create_bus_from_namespace(ns, **kwargs)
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
        usage = isinstance(cause, (argparse.ArgumentError, ValueError)) or (
            isinstance(cause, NotImplementedError) and not isinstance(cause, can.CanError))
        err = ToolError if usage else BusError
        raise err(f"cannot open {iface} channel {chan!s}: {text}") from None
    if link_down(bus):
        bus.shutdown()
        name = getattr(bus, "channel", "?")
        raise BusError(f"cannot use {getattr(ns, 'interface', '?')} channel {name}: the "
                       f"interface is down (ip link set {name} up)")
    return bus


def link_down(bus, sysfs: str = "/sys/class/net") -> bool:
    """True for a SocketCAN bus whose interface is not up: binding to it works,
    but a send fails and nothing is ever received (a logger would record
    nothing and call it a success)."""
    name = getattr(bus, "channel", None)
    if type(bus).__name__ != "SocketcanBus" or not isinstance(name, str) or not name \
            or "/" in name:
        return False
    try:
        with open(os.path.join(sysfs, name, "flags"), encoding="ascii") as f:
            return not int(f.read().strip(), 16) & 0x1  # IFF_UP
    except (OSError, ValueError):
        return False


def announce_ready(prog: str, bus: can.BusABC) -> None:
    """The one line a tool prints on stderr once it is on the bus (also with
    --quiet): '<prog>: ready on <channel>'.  Whoever starts it waits for this line
    instead of sleeping (python-can and cantools import in seconds under the
    guest's emulation)."""
    print(f"{prog}: ready on {bus.channel_info}", file=sys.stderr, flush=True)


def add_dbc_argument(parser: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    parser.add_argument("--dbc", metavar="FILE",
                        help="the protocol's DBC (default: $IWIP_DBC, else the one installed "
                             "with the tools, else the repository's firmware/protocol/iwip.dbc)")


def use_dbc(path: str | None) -> None:
    """Make PATH (from --dbc; None: keep the default) the DBC that load_dbc()
    reads, in this process and in the tools it starts ($IWIP_DBC)."""
    global DBC_PATH
    if path:
        DBC_PATH = os.path.abspath(path)
        os.environ["IWIP_DBC"] = DBC_PATH


def load_dbc(path: str | None = None) -> Any:
    """The DBC as a cantools database (PATH, else the one use_dbc/default_dbc chose):
    a file that is missing or does not parse is a ToolError (exit 2)."""
    import cantools

    path = path or DBC_PATH
    try:
        return cantools.database.load_file(path)
    except Exception as e:  # noqa: BLE001
        raise ToolError(f"{path}: cannot load the DBC: {e}") from None


def run_main(prog: str, fn, argv=None) -> int:
    """Run fn(argv) and turn ToolError (its status: 2, BusError 3) and
    KeyboardInterrupt (130) into exit codes.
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
        return fail(prog, str(e), e.status)
    except KeyboardInterrupt:
        return 130
