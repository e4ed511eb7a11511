"""Build hook of the iwip-tools package (the metadata is in pyproject.toml).

The wheel carries the protocol's DBC as iwip_tools/data/iwip.dbc, copied at
build time from the repository's firmware/protocol/iwip.dbc: the one copy in
the repository stays the only source, and an installed tool finds the DBC
through importlib.resources from any directory (iwip_tools/common.py). An
editable install (pip install -e ./tools) copies nothing: the tools then read
the repository's file directly."""
import os
import shutil

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = os.path.dirname(os.path.abspath(__file__))
DBC = os.path.join(HERE, "..", "firmware", "protocol", "iwip.dbc")


class BuildPyWithDbc(build_py):
    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return
        if not os.path.isfile(DBC):
            raise SystemExit(f"iwip-tools: {os.path.normpath(DBC)}: no DBC to package (build "
                             "the wheel from the repository's tools/ directory)")
        dst = os.path.join(self.build_lib, "iwip_tools", "data")
        os.makedirs(dst, exist_ok=True)
        shutil.copyfile(DBC, os.path.join(dst, "iwip.dbc"))


setup(cmdclass={"build_py": BuildPyWithDbc})
