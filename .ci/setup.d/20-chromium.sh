#!/usr/bin/env bash
# Debian's chromium for tests/test_viewer.py: installed with apt-get when missing (needs root).
set -euo pipefail
if command -v chromium >/dev/null || command -v chromium-browser >/dev/null; then
  exit 0
fi
if ! command -v apt-get >/dev/null; then
  echo "missing part: chromium (no apt-get here to install Debian's chromium)" >&2; exit 1
fi
if [ "$(id -u)" -ne 0 ]; then
  echo "missing part: chromium (apt-get install chromium needs root)" >&2; exit 1
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq chromium >/dev/null
command -v chromium >/dev/null || { echo "missing part: chromium (installed but not on PATH)" >&2; exit 1; }
