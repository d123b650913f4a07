"""Run outputs: atomic file writing, report.json / report.md, CSV tables, JUnit."""
