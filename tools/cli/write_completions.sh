#!/bin/sh
# write_completions.sh DIR TORQUELAB TORQUELAB_HAL TORQUELAB_SUPERVISOR: the bash completion of the
# three programs, from their own command-line definitions, into DIR (the build runs it).
set -e
dir=$1
mkdir -p "$dir"
"$2" completion bash >"$dir/torquelab"
"$3" --bash-completion >"$dir/torquelab-hal"
"$4" --bash-completion >"$dir/torquelab-supervisor"
