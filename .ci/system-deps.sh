#!/bin/sh
# System packages the project needs beyond PyPI: Mesa's EGL for MuJoCo's off-screen renderer,
# Chromium for the report and 3-D view tests, Xvfb for the (slow) test of MuJoCo's viewer. Installed only when missing (needs root, as in CI).
set -e
need=""
for pkg in libegl1 libegl-mesa0 libgl1-mesa-dri chromium xvfb xauth; do
    dpkg -s "$pkg" 2>/dev/null | grep -q '^Status: install ok installed' || need="$need $pkg"
done
if [ -n "$need" ]; then
    if [ "$(id -u)" != "0" ]; then
        echo "system-deps: missing$need; install them with apt-get (needs root)" >&2
        exit 0
    fi
    echo "system-deps: installing$need"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    # shellcheck disable=SC2086
    apt-get install -y -qq --no-install-recommends $need >/dev/null
fi
