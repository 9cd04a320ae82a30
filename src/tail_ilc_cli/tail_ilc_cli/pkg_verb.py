"""``ros2 pkg executables|list|prefix|xml`` as ros2pkg (jazzy) gives them, from the ament
index on AMENT_PREFIX_PATH (the standard library only: it works before ROS is imported).
A package not found: ros2pkg's message on stderr and exit 1."""
from __future__ import annotations

import argparse
import os
import sys
import xml.etree.ElementTree as ET

from tail_ilc_core.ament_index import package_prefix

PACKAGE_NOT_FOUND = "Package not found"


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="ros2 pkg", description="Various package related "
                                "sub-commands")
    verbs = p.add_subparsers(dest="sub", required=True, title="Commands", metavar="")
    e = verbs.add_parser("executables", help="Output a list of package specific executables",
                         description="Output a list of package specific executables")
    e.add_argument("package_name", nargs="?", help="The package name")
    e.add_argument("--full-path", action="store_true", help="Show full path of each "
                   "executable")
    verbs.add_parser("list", help="Output a list of available packages",
                     description="Output a list of available packages")
    x = verbs.add_parser("prefix", help="Output the prefix path of a package",
                         description="Output the prefix path of a package")
    x.add_argument("package_name", help="The package name")
    x.add_argument("--share", action="store_true", help="Show share directory for the "
                   "package")
    m = verbs.add_parser("xml", help="Output the XML of the package manifest or a specific "
                         "tag", description="Output the XML of the package manifest or a "
                         "specific tag")
    m.add_argument("package_name", help="The package name")
    m.add_argument("-t", "--tag", help="The XML tag to output (e.g. 'version')")
    return p


def package_names() -> list[str]:
    """Every package of the ament index on AMENT_PREFIX_PATH, sorted."""
    names = set()
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        index = os.path.join(prefix, "share", "ament_index", "resource_index", "packages")
        if prefix and os.path.isdir(index):
            names.update(os.listdir(index))
    return sorted(names)


def executable_paths(prefix: str, package: str) -> list[str]:
    """Every executable file under ``<prefix>/lib/<package>``, dot folders skipped."""
    paths = []
    for dirpath, dirnames, filenames in os.walk(os.path.join(prefix, "lib", package)):
        dirnames[:] = sorted(d for d in dirnames if not d.startswith("."))
        for filename in sorted(filenames):
            path = os.path.join(dirpath, filename)
            if os.access(path, os.X_OK):
                paths.append(path)
    return paths


def main(argv: list[str]) -> int:
    args = parser().parse_args(argv)
    if args.sub == "list":
        print("\n".join(package_names()))
        return 0
    if args.sub == "executables":
        for package in [args.package_name] if args.package_name else package_names():
            prefix = package_prefix(package)
            if prefix is None:
                print(f"Package '{package}' not found", file=sys.stderr)
                return 1
            for path in sorted(executable_paths(prefix, package)):
                print(path if args.full_path else f"{package} {os.path.basename(path)}")
        return 0
    prefix = package_prefix(args.package_name)
    if prefix is None:
        print(PACKAGE_NOT_FOUND, file=sys.stderr)
        return 1
    share = os.path.join(prefix, "share", args.package_name)
    if args.sub == "prefix":
        print(share if args.share else prefix)
        return 0
    manifest = os.path.join(share, "package.xml")
    if not os.path.isfile(manifest):
        print("Package XML manifest not found", file=sys.stderr)
        return 1
    tree = ET.parse(manifest)
    if args.tag is None:
        ET.dump(tree)
        return 0
    elements = tree.getroot().findall(args.tag)
    if not elements:
        print("XML tag not found", file=sys.stderr)
        return 1
    for element in elements:
        print(element.text)
    return 0
