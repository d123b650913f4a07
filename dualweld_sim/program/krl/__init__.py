"""KUKA KRL (KR C4, KSS 8.3): ``writer`` and ``reader`` (robot + positioner cell)."""
from __future__ import annotations

from ..registry import Dialect
from . import reader, writer

DIALECT = Dialect(name="krl", controller="KUKA KR C4, KSS 8.3 KRL", folder="krl",
                  cells=("my2019_positioner",), render=writer.render, read=reader.read,
                  detect=reader.detect)
