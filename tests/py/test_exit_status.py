"""docs/exit-status.md is the one table of exit statuses (issue 14: a bus that
could not be opened was 2 for iwip-log/-inject/-replay, 3 for
iwip-gateway/-fw/-sim/-sil).  It lists every tool, each tool's --help names
the same statuses, and every tool that opens a bus exits 3 on an interface
that does not exist (on this host, which has no SocketCAN, the open fails
too; in the vcan guest, or natively, there is no such interface)."""
import glob
import os
import re
import subprocess
import sys

import pytest

try:
    import tomllib
except ImportError:  # Python < 3.11
    tomllib = pytest.importorskip("tomli")

from conftest import BUILD, ROOT

DOC = os.path.join(ROOT, "docs", "exit-status.md")
SCRIPTS = tomllib.load(open(os.path.join(ROOT, "tools", "pyproject.toml"), "rb"))["project"]["scripts"]
ENV = dict(os.environ, PYTHONPATH=os.path.join(ROOT, "tools"), IWIP_BUILD=BUILD)
for _k in ("CAN_INTERFACE", "CAN_CHANNEL", "CAN_BITRATE", "CAN_CONFIG"):
    ENV.pop(_k, None)
C_TOOLS = ("build/mil", "build/iwip-fw", "build/iwip-sim")
NO_SUCH = "iwipnosuch0"


def _table():
    """{tool: {column: cell}} from the Markdown table (column '0'..'7', 'other')."""
    lines = [ln.strip() for ln in open(DOC, encoding="utf-8") if ln.strip().startswith("|")]
    head = [c.strip() for c in lines[0].strip("|").split("|")]
    assert head[0] == "tool" and head[1:] == [str(i) for i in range(8)] + ["other"], head
    rows = {}
    for ln in lines[2:]:
        cells = [c.strip() for c in ln.strip("|").split("|")]
        assert len(cells) == len(head), ln
        name = re.match(r"`([^`]+)`", cells[0]).group(1)
        assert name not in rows, f"{name} twice"
        rows[name] = dict(zip(head[1:], cells[1:]))
    return rows


TABLE = _table()


def _codes(row):
    """The statuses a row gives (a cell that is '-' or only passes CMD's on: none)."""
    out = set()
    for col in map(str, range(8)):
        cell = row[col]
        if cell not in ("–", "-", "") and not cell.startswith("`run`: CMD's"):
            out.add(int(col))
    out |= {int(n) for n in re.findall(r"\b(\d{2,3})\b", row["other"])}
    return out


def _help_cmd(name):
    if name in C_TOOLS:
        return [os.path.join(BUILD, os.path.basename(name)), "--help"]
    if name in SCRIPTS:
        return [sys.executable, "-m", SCRIPTS[name].split(":")[0], "--help"]
    if name.startswith("python -m "):
        return [sys.executable, "-m", name.split()[-1], "--help"]
    if name == "tools/vcan":
        return [os.path.join(ROOT, "tools", "vcan"), "--help"]
    if name.endswith(".py"):
        return [sys.executable, os.path.join(ROOT, name), "--help"]
    raise AssertionError(f"no way to run {name}")


def exit_paragraph(text):
    """The help's exit-status paragraph, whitespace collapsed, from its first code on."""
    m = re.search(r"(?i)\bexit\s+status\b[^:]{0,40}:", text) or re.search(r"\bExit (?=\d)", text)
    if m is None:
        return None
    rest = text[m.end():]
    para = re.split(r"\n\s*\n", rest, maxsplit=1)[0]
    return " ".join(para.split())


def listed_codes(para):
    """Codes the paragraph lists as items: at its start or after ', ' '; ' ': '
    (also '2/3' and '130/143/129')."""
    out = set()
    for m in re.finditer(r"(?:^|[,;:]\s)(\d{1,3}(?:/\d{1,3})*)(?=[\s,.;:]|$)", para):
        out |= {int(x) for x in m.group(1).split("/")}
    return out


def mentioned_codes(para):
    out = {int(n) for n in re.findall(r"(?<![\w.-])(\d{1,3})(?![\w.-])", para)}
    for a, b in re.findall(r"\b(\d{1,3}) to (\d{1,3})\b", para):
        out |= set(range(int(a), int(b) + 1))
    return out


def test_the_parser_of_help_paragraphs():
    para = exit_paragraph("x\n\nexit status (docs): 0 ran, 2 bad, 3 CAN (4 to 6: json; 4 and 6:\n"
                          "x), 130 SIGINT.\n\nENVIRONMENT 99")
    assert listed_codes(para) == {0, 2, 3, 4, 130}
    assert mentioned_codes(para) == {0, 2, 3, 4, 5, 6, 130}
    para = exit_paragraph("Exit 0 if every target holds, 1 if not, 2/3 usage or run errors.")
    assert listed_codes(para) == {0, 1, 2, 3}
    assert exit_paragraph("-h, --help  show this help message and exit") is None


def test_the_table_lists_every_tool():
    names = set(TABLE)
    assert set(SCRIPTS) <= names, sorted(set(SCRIPTS) - names)
    assert set(C_TOOLS) <= names
    assert {"tools/vcan", "tools/docs_tables.py"} <= names
    script_modules = {v.split(":")[0] for v in SCRIPTS.values()}
    # every module the Makefile runs, and every module with a main()
    mk = "".join(open(f, encoding="utf-8").read()
                 for f in [os.path.join(ROOT, "Makefile"), *glob.glob(os.path.join(ROOT, "*", "*.mk")),
                           *glob.glob(os.path.join(ROOT, "*", "*", "*.mk")),
                           *glob.glob(os.path.join(ROOT, "*", "*", "*", "*.mk"))])
    run = {f"iwip_tools.{m}" for m in re.findall(r"-m iwip_tools\.(\w+)", mk)}
    with_main = {f"iwip_tools.{os.path.basename(f)[:-3]}"
                 for f in glob.glob(os.path.join(ROOT, "tools", "iwip_tools", "*.py"))
                 if re.search(r"^def main\(", open(f, encoding="utf-8").read(), re.M)}
    with_main |= {f"iwip_tools.{os.path.basename(os.path.dirname(f))}"  # packages (python -m)
                  for f in glob.glob(os.path.join(ROOT, "tools", "iwip_tools", "*", "__main__.py"))}
    assert run and run <= with_main
    # a launcher in tools/ (tools/vcan runs iwip_tools.vcan) documents its package
    launched = set()
    for f in glob.glob(os.path.join(ROOT, "tools", "*")):
        if os.path.isfile(f) and f"tools/{os.path.basename(f)}" in names:
            with open(f, encoding="utf-8", errors="replace") as fh:
                launched |= {f"iwip_tools.{m}" for m in re.findall(r"from iwip_tools\.(\w+)", fh.read())}
    for mod in sorted(run | with_main):
        assert mod in script_modules or mod in launched or f"python -m {mod}" in names, \
            f"{mod} not in {DOC}"


@pytest.mark.parametrize("name", sorted(TABLE))
def test_help_names_the_statuses_of_the_table(name):
    r = subprocess.run(_help_cmd(name), capture_output=True, text=True, env=ENV, cwd=ROOT,
                       timeout=120)
    assert r.returncode == 0, (name, r.stderr)
    para = exit_paragraph(r.stdout)
    assert para, f"{name} --help has no exit-status paragraph"
    want = _codes(TABLE[name])
    assert listed_codes(para) <= want, (name, sorted(listed_codes(para) - want), para)
    assert want <= mentioned_codes(para), (name, sorted(want - mentioned_codes(para)), para)


def _tool_cmd(name, tmp_path):
    py = [sys.executable, "-m"]
    if name == "iwip-inject":
        return py + ["iwip_tools.inject", "-i", "socketcan", "-c", NO_SUCH, "constant",
                     "--offset", "0"]
    if name == "iwip-log":
        return py + ["iwip_tools.log", "-i", "socketcan", "-c", NO_SUCH, str(tmp_path / "x.log")]
    if name == "iwip-replay":
        log = tmp_path / "r.log"
        log.write_text("(1.000000) vcan0 110#0011223344556677\n")
        return py + ["iwip_tools.replay", "-i", "socketcan", "-c", NO_SUCH, str(log)]
    if name == "iwip-gateway":
        return py + ["iwip_tools.gateway", "--fw-channel", NO_SUCH, "--plant-channel",
                     "iwipnosuch1", "--log", str(tmp_path / "f.csv")]
    if name == "iwip-sil":
        return py + ["iwip_tools.sil", "paper_sine", "--channel", NO_SUCH]
    if name == "python -m iwip_tools.faults":
        return py + ["iwip_tools.faults", "--only", "clean", "--channels",
                     f"{NO_SUCH},iwipnosuch1", "--out", str(tmp_path / "faults")]
    exe = os.path.join(BUILD, os.path.basename(name))
    return [exe, "paper_sine", "--iface", NO_SUCH] + (["--quiet"] if "sim" in name else [])


BUS_TOOLS = ["iwip-inject", "iwip-log", "iwip-replay", "iwip-gateway", "build/iwip-fw",
             "build/iwip-sim", "iwip-sil", "python -m iwip_tools.faults"]


@pytest.mark.parametrize("name", BUS_TOOLS)
def test_a_bus_that_does_not_exist_is_exit_3(name, tmp_path):
    for exe in ("iwip-fw", "iwip-sim"):
        if not os.access(os.path.join(BUILD, exe), os.X_OK):
            pytest.fail(f"{BUILD}/{exe} is not built (make test-py builds it)")
    r = subprocess.run(_tool_cmd(name, tmp_path), capture_output=True, text=True, env=ENV,
                       cwd=ROOT, timeout=300)
    assert r.returncode == 3, (name, r.returncode, r.stderr[-2000:])
    assert re.search(r"\b(bus|CAN)\b", TABLE[name]["3"]), TABLE[name]["3"]
    if name not in ("iwip-sil", "python -m iwip_tools.faults"):  # they report their children
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and NO_SUCH in lines[0], (name, r.stderr)
