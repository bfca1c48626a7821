#!/usr/bin/env bash
# The virtual environment with the derive and test extras (Makefile: make setup).
set -euo pipefail
make setup
