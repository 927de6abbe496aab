#!/usr/bin/env bash
# Install the Debian packages listed in scripts/system_packages.txt (needs root, or sudo).
# Tests that need one of them skip with the reason outside CI and fail inside CI (CI=true).
set -euo pipefail
cd "$(dirname "$0")"
mapfile -t packages < <(sed -e 's/#.*//' -e 's/[[:space:]]//g' system_packages.txt | grep -v '^$')
if ((${#packages[@]} == 0)); then
    exit 0
fi
run_as_root=()
if [[ $(id -u) != 0 ]]; then
    run_as_root=(sudo)
fi
missing=()
for package in "${packages[@]}"; do
    if ! dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed"; then
        missing+=("$package")
    fi
done
if ((${#missing[@]} == 0)); then
    exit 0
fi
"${run_as_root[@]}" apt-get update -q
DEBIAN_FRONTEND=noninteractive "${run_as_root[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"
