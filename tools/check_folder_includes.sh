#!/usr/bin/env bash
# Checks that the source folders include each other without a cycle (ARCHITECTURE.md, "Layers"): for every
# #include "..." in kernels/ and runtime/<folder>/, an edge from the including folder to the included one's;
# tsort refuses a loop. Prints the folder graph (with --graph) and exits 1 on a cycle.
set -euo pipefail
cd "$(dirname "$0")/.."
folder_of() {
  case $1 in
    kernels/*) echo kernels ;;
    runtime/*/*) echo "${1%%/*}/$(echo "$1" | cut -d/ -f2)" ;;
    runtime/*) echo runtime ;;
    *) echo "outside:$1" ;;
  esac
}
edges=$(
  for dir in kernels runtime/*/; do
    dir=${dir%/}
    from=$(folder_of "$dir/x")
    grep -rhoE '^#include "[^"]+"' "$dir" --include='*.hpp' --include='*.cpp' --include='*.h' 2>/dev/null |
      sed -E 's/#include "(.*)"/\1/' | while read -r inc; do
        to=$(folder_of "$inc")
        if [ "$to" != "$from" ]; then echo "$from $to"; fi
      done
  done | sort -u
)
if [ "${1:-}" = "--graph" ]; then echo "$edges" | awk '{g[$1] = g[$1] " " $2} END {for (f in g) print f " ->" g[f]}' | sort; fi
if ! echo "$edges" | tsort >/dev/null 2>/tmp/spreadsim-folder-includes.log; then
  cat /tmp/spreadsim-folder-includes.log
  echo "check_folder_includes: the folders above include each other in a cycle"
  exit 1
fi
echo "check_folder_includes: $(echo "$edges" | wc -l) folder edges, no cycle"
