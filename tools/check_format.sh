#!/usr/bin/env bash
# Checks that every C and C++ source follows .clang-format (clang-format 14, Debian 12's); CI runs it.
#   --fix  reformats the files in place instead.
# Installs clang-format if it is missing (apt-get, like tools/setup.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v clang-format >/dev/null; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends clang-format >/dev/null
fi
# tracked files and new ones not yet added (not the ignored): a new file is checked before its first commit
mapfile -t files < <(git ls-files --cached --others --exclude-standard '*.cpp' '*.hpp' '*.h' '*.c')
if [ "${1:-}" = "--fix" ]; then
  clang-format -i "${files[@]}"
  exit 0
fi
if ! clang-format --dry-run --Werror "${files[@]}" 2>/tmp/spreadsim-format.log; then
  grep -E '^[^ ].*: (error|warning):' /tmp/spreadsim-format.log | cut -d: -f1 | sort -u | sed 's/^/  not formatted: /'
  echo "check_format: run 'bash tools/check_format.sh --fix' (clang-format $(clang-format --version | grep -oE '[0-9]+\.[0-9.]+'))"
  exit 1
fi
echo "check_format: ${#files[@]} files follow .clang-format"
