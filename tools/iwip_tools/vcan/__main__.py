"""python3 -m iwip_tools.vcan: the same as tools/vcan."""
import sys

from .cli import main

sys.exit(main())
