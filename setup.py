"""Package discovery for the fixed top-level layout.

The user's layout fixes the folders (``server/``, ``client/``, ``robot_bridge/``,
``ontology/``); the import names say what each one is. pyproject.toml holds all
metadata; this file only maps folders to import names, including every subpackage,
so that a new subpackage needs no edit here.
"""

from setuptools import find_packages, setup

PACKAGE_FOLDERS = {
    "artprof_server": "server",
    "artprof": "client",
    "artprof_bridge": "robot_bridge",
    "artprof_ontology": "ontology",
}

packages = []
package_dir = {}
for name, folder in PACKAGE_FOLDERS.items():
    packages.append(name)
    package_dir[name] = folder
    for sub in find_packages(folder):
        packages.append(f"{name}.{sub}")
        package_dir[f"{name}.{sub}"] = f"{folder}/{sub.replace('.', '/')}"

setup(packages=packages, package_dir=package_dir)
