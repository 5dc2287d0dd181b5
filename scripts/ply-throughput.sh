#!/usr/bin/env bash
# Measures `rotbatch rotate` on a 10-million-point binary PLY (float x y z) against a plain
# copy of the same file (`cat a > b; sync b`: rotbatch syncs its output before renaming it),
# interleaved, best of N runs each.
# Usage: scripts/ply-throughput.sh [DIR] [RUNS]   (DIR defaults to /dev/shm, else /tmp)
set -euo pipefail
cd "$(dirname "$0")/.."
dir=${1:-$( [[ -d /dev/shm ]] && echo /dev/shm || echo /tmp )}
runs=${2:-5}
n=10000000
cargo build --release --quiet --bin rotbatch
bin=target/release/rotbatch
src="$dir/rotbatch-bench-10m.ply"
if [[ ! -f "$src" ]]; then
    python3 - "$src" "$n" <<'PY'
import sys
from array import array
path, n = sys.argv[1], int(sys.argv[2])
a = array('f', bytes(12 * n))
for i in range(0, 3 * n, 3):
    a[i] = (i % 1000) * 0.1; a[i + 1] = ((i // 1000) % 1000) * 0.1; a[i + 2] = (i // 1000000) * 0.1
if sys.byteorder != 'little':
    a.byteswap()
with open(path, 'wb') as f:
    f.write(f"ply\nformat binary_little_endian 1.0\nelement vertex {n}\nproperty float x\n"
            f"property float y\nproperty float z\nend_header\n".encode())
    a.tofile(f)
PY
fi
best() { sort -n | head -1; }
t() { local s e; s=$(date +%s.%N); "$@" >/dev/null; e=$(date +%s.%N); echo "$e - $s" | bc; }
cat >/dev/null <"$src"
copy=(); rot=()
for _ in $(seq "$runs"); do
    rm -f "$dir/rb-copy.ply" "$dir/rb-out.ply"
    copy+=("$(t sh -c "cat '$src' > '$dir/rb-copy.ply' && sync '$dir/rb-copy.ply'")")
    rot+=("$(t "$bin" rotate "$src" "$dir/rb-out.ply" --euler ZYX:10,20,30 --translate 1,2,3)")
done
c=$(printf '%s\n' "${copy[@]}" | best); r=$(printf '%s\n' "${rot[@]}" | best)
printf 'copy (cat+sync): %.3f s  %6.1f Mpoints/s\n' "$c" "$(echo "$n / $c / 1000000" | bc -l)"
printf 'rotbatch rotate: %.3f s  %6.1f Mpoints/s  (%.2f of the copy rate)\n' "$r" \
    "$(echo "$n / $r / 1000000" | bc -l)" "$(echo "$c / $r" | bc -l)"
rm -f "$dir/rb-copy.ply" "$dir/rb-out.ply"
