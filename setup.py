"""Package discovery for the fixed top-level layout.

The user's layout fixes the folders (``server/``, ``client/``, ``robot_bridge/``,
``ontology/``); the import names say what each one is. pyproject.toml holds all
metadata; this file only maps folders to import names, including every subpackage,
so that a new subpackage needs no edit here.
"""

from setuptools import find_namespace_packages, setup

PACKAGE_FOLDERS = {
    "artprof_server": "server",
    "artprof": "client",
    "artprof_bridge": "robot_bridge",
    "artprof_ontology": "ontology",
}

NOT_PACKAGES = ["*__pycache__*", "examples", "examples.*", "*.examples", "*.examples.*"]

packages = []
package_dir = {}
for name, folder in PACKAGE_FOLDERS.items():
    packages.append(name)
    package_dir[name] = folder
    # namespace packages too: folders of data only (the console's static files, the
    # rules, the scenes, the ROS definitions) are packages to setuptools, so their
    # package-data is kept (setuptools warns that it will drop it otherwise); the
    # examples are read in the repository, not installed
    for sub in find_namespace_packages(folder, exclude=NOT_PACKAGES):
        packages.append(f"{name}.{sub}")
        package_dir[f"{name}.{sub}"] = f"{folder}/{sub.replace('.', '/')}"

setup(packages=packages, package_dir=package_dir)
