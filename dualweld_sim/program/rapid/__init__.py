"""ABB RAPID (IRC5, RobotWare 6, MultiMove + Arc): ``writer`` and ``reader``."""
from __future__ import annotations

from ..registry import Dialect
from . import reader, writer

DIALECT = Dialect(name="rapid", controller="ABB IRC5, RobotWare 6 RAPID (MultiMove, Arc)",
                  folder="rapid", cells=("zhang2012", "my2019_positioner"),
                  render=writer.render, read=reader.read, detect=reader.detect)
