"""Build hook of the iwip-tools package (the metadata is in pyproject.toml).

The wheel carries the protocol's DBC as iwip_tools/data/iwip.dbc and the plant
parameter sets as iwip_tools/data/plant_sets.h, copied at build time from the
repository's firmware/protocol/iwip.dbc and host_sim/plant_sets.h: the one
copy in the repository stays the only source, and an installed tool finds
them through importlib.resources from any directory (iwip_tools/common.py,
iwip_tools/plant_sets.py). An editable install (pip install -e ./tools)
copies nothing: the tools then read the repository's files directly."""
import os
import shutil

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = os.path.dirname(os.path.abspath(__file__))
DBC = os.path.join(HERE, "..", "firmware", "protocol", "iwip.dbc")
PLANT_SETS = os.path.join(HERE, "..", "host_sim", "plant_sets.h")


class BuildPyWithDbc(build_py):
    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return
        dst = os.path.join(self.build_lib, "iwip_tools", "data")
        os.makedirs(dst, exist_ok=True)
        for src in (DBC, PLANT_SETS):
            if not os.path.isfile(src):
                raise SystemExit(f"iwip-tools: {os.path.normpath(src)}: missing, nothing to package "
                                 "(build the wheel from the repository's tools/ directory)")
            shutil.copyfile(src, os.path.join(dst, os.path.basename(src)))


setup(cmdclass={"build_py": BuildPyWithDbc})
