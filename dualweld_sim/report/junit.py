"""Checks as JUnit XML, one test case per check, for CI dashboards."""
from __future__ import annotations

from xml.etree import ElementTree as ET


def junit_xml(report: dict) -> str:
    checks = report["checks"]
    suite = ET.Element("testsuite", name=f"dualweld.{report['scene']}", tests=str(len(checks)),
                       failures=str(sum(not c["passed"] for c in checks)))
    for c in checks:
        case = ET.SubElement(suite, "testcase", classname=f"dualweld.{report['scene']}",
                             name=c["name"])
        if not c["passed"]:
            f = ET.SubElement(case, "failure", message=f"{c['value']} {c['unit']} vs limit "
                                                        f"{c['limit']} {c['unit']}")
            f.text = c.get("detail", "")
    return ET.tostring(suite, encoding="unicode") + "\n"
