#!/usr/bin/env bash
# Parquet at file speed: `rotbatch rotate in.parquet out.parquet` on a 10M-point file tiled
# from the real test data (autzen_trim.laz, PDAL's column names and types), against the
# pyarrow script a user would write instead (read the table, rotate X, Y, Z with numpy,
# write it with the same codec), in the same run, best of RUNS each, files in the page cache.
#
# Usage: scripts/parquet-throughput.sh [DIR] [RUNS] [THREADS] [CODEC]
#   DIR      where the generated files go (default /dev/shm, else /tmp); never committed
#   RUNS     repetitions, best taken (default 3)
#   THREADS  --threads for rotbatch (default: all cores); pyarrow uses its own pool (all cores)
#   CODEC    the input's (and so both outputs') compression: snappy (PDAL's), zstd, … (default snappy)
# pyarrow and numpy go to a venv under .cache/venv-parquet (created on first use). With
# ROTBATCH_WRITE_DOCS=1 the table replaces the "parquet" block of docs/benchmarks.md.
set -euo pipefail
cd "$(dirname "$0")/.."
dir=${1:-$( [[ -d /dev/shm ]] && echo /dev/shm || echo /tmp )}
runs=${2:-3}
threads=${3:-$(nproc)}
codec=${4:-snappy}
data=.cache/testdata
[[ -f $data/laspy/autzen_trim.laz ]] || {
    echo "no test data in $data: run scripts/fetch-test-data.sh first" >&2; exit 1; }
venv=.cache/venv-parquet
if [[ ! -x $venv/bin/python ]]; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install -q pyarrow numpy
fi
py=$venv/bin/python
cargo build --release --quiet --bin rotbatch
bin=$(pwd)/target/release/rotbatch
n=10000000
w=$dir/rotbatch-parquet
mkdir -p "$w"
in=$w/big-$codec.parquet
if [[ ! -f $in ]]; then
    # rotbatch writes the LAZ's points with PDAL's names (X, Y, Z doubles, Intensity u16, …);
    # pyarrow tiles them to n rows (X shifted per copy) in its default row groups.
    "$bin" rotate "$data/laspy/autzen_trim.laz" "$w/autzen.parquet" --quat 1,0,0,0 --force >/dev/null 2>&1
    "$py" - "$w/autzen.parquet" "$in" "$n" "$codec" <<'PY'
import sys, numpy as np, pyarrow as pa, pyarrow.parquet as pq
src, out, n, codec = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
t = pq.read_table(src)
cnt = t.num_rows
copies = -(-n // cnt)
big = pa.concat_tables([t] * copies).slice(0, n)
x = big.column("X").to_numpy()
width = x.max() - x.min() + 100.0
shift = (np.arange(n) // cnt) * width
big = big.set_column(big.schema.get_field_index("X"), "X", pa.array(x + shift))
pq.write_table(big, out, compression=codec)
PY
fi

cat >"$w/pyarrow_rot.py" <<'PY'
# What a pyarrow user writes: read, rotate X, Y, Z with numpy, write with the input's codec.
import sys, numpy as np, pyarrow as pa, pyarrow.parquet as pq
src, out = sys.argv[1], sys.argv[2]
a, b, c = np.radians([30, 20, 10])
cz, sz, cy, sy, cx, sx = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
m = (np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]]) @ np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
     @ np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]]))
f = pq.ParquetFile(src)
codec = f.metadata.row_group(0).column(0).compression.lower()
t = f.read()
p = np.vstack([t.column(k).to_numpy() for k in ("X", "Y", "Z")])
q = m @ p
for k, row in zip(("X", "Y", "Z"), q):
    t = t.set_column(t.schema.get_field_index(k), k, pa.array(row))
pq.write_table(t, out, compression=codec)
PY

best() { sort -n | head -1; }
t() { local s e; s=$(date +%s.%N); "$@" >/dev/null 2>&1; e=$(date +%s.%N); echo "$e - $s" | bc; }
time_best() { local r=(); for _ in $(seq "$runs"); do r+=("$(t "$@")"); done; printf '%s\n' "${r[@]}" | best; }
# Peak RSS (KiB) and CPU seconds (user + system) of one run: the CPU time is what a loaded
# machine does not inflate.
rss() { /usr/bin/time -o "$w/rss.txt" -f "%M %U %S" "$@" >/dev/null 2>&1; tail -1 "$w/rss.txt"; }

cat "$in" >/dev/null
size=$(echo "$(stat -c %s "$in") / 1000000" | bc -l)
cols=$("$py" -c "import pyarrow.parquet as pq,sys; f=pq.ParquetFile(sys.argv[1]); print(f.metadata.num_columns, f.metadata.num_row_groups)" "$in")
c=$(time_best sh -c "cat '$in' > '$w/out.cat' && sync '$w/out.cat'")
r=$(time_best "$bin" rotate "$in" "$w/out.parquet" --euler ZYX:30,20,10 --threads "$threads" --force)
r1=$(time_best "$bin" rotate "$in" "$w/out.parquet" --euler ZYX:30,20,10 --threads 1 --force)
p=$(time_best "$py" "$w/pyarrow_rot.py" "$in" "$w/py.parquet")
read -r rm_rss rm_u rm_s <<<"$(rss "$bin" rotate "$in" "$w/out.parquet" --euler ZYX:30,20,10 --threads "$threads" --force)"
read -r py_rss py_u py_s <<<"$(rss "$py" "$w/pyarrow_rot.py" "$in" "$w/py.parquet")"
rm_cpu=$(echo "$rm_u + $rm_s" | bc -l); py_cpu=$(echo "$py_u + $py_s" | bc -l)
pyv=$("$py" -c "import pyarrow; print(pyarrow.__version__)")
# The two outputs hold the same points (to f64 rounding): checked, not assumed.
"$py" - "$w/out.parquet" "$w/py.parquet" <<'PY'
import sys, numpy as np, pyarrow.parquet as pq
a, b = pq.read_table(sys.argv[1]), pq.read_table(sys.argv[2])
assert a.schema.names == b.schema.names and a.num_rows == b.num_rows
for k in ("X", "Y", "Z"):
    d = np.abs(a.column(k).to_numpy() - b.column(k).to_numpy()).max()
    assert d < 1e-6, (k, d)
for k in a.schema.names:
    if k not in ("X", "Y", "Z"):
        assert a.column(k).equals(b.column(k)), k
print("outputs agree (X, Y, Z within 1e-6, every other column equal)")
PY
md=$w/parquet.md
{
    read -r ncol nrg <<<"$cols"
    echo "10M points, $ncol columns in $nrg row groups, named as PDAL names them, tiled from \`autzen_trim.laz\`"
    printf '(%.0f MB, %s), page cache, `--euler ZYX:30,20,10`, best of %s, measured %s by\n' \
        "$size" "$codec" "$runs" "$(date -u '+%Y-%m-%d %H:%M UTC')"
    echo "\`scripts/parquet-throughput.sh\` (load average at start: $(cut -d' ' -f1 /proc/loadavg) on $(nproc) cores)."
    echo
    echo "| job | time | Mpoints/s | CPU time | peak RSS | rotbatch is |"
    echo "|---|---:|---:|---:|---:|---:|"
    printf '| `cat IN > OUT` | %.2f s | %.1f | – | – | – |\n' "$c" "$(echo "$n / $c / 1000000" | bc -l)"
    printf '| rotbatch rotate, %s threads | %.2f s | %.1f | %.2f s | %d MiB | – |\n' "$threads" "$r" "$(echo "$n / $r / 1000000" | bc -l)" "$rm_cpu" "$((rm_rss / 1024))"
    printf '| rotbatch rotate, 1 thread | %.2f s | %.1f | – | – | – |\n' "$r1" "$(echo "$n / $r1 / 1000000" | bc -l)"
    printf '| pyarrow %s + numpy (read, rotate, write) | %.2f s | %.1f | %.2f s | %d MiB | %.2f× faster (%.2f× less CPU) |\n' "$pyv" "$p" "$(echo "$n / $p / 1000000" | bc -l)" "$py_cpu" "$((py_rss / 1024))" "$(echo "$p / $r" | bc -l)" "$(echo "$py_cpu / $rm_cpu" | bc -l)"
} >"$md"
if [[ ${ROTBATCH_WRITE_DOCS:-0} == 1 ]]; then
    python3 - docs/benchmarks.md "$md" <<'PY'
import sys
doc, md = sys.argv[1], open(sys.argv[2]).read()
text = open(doc).read()
a, b = "<!-- parquet:begin -->", "<!-- parquet:end -->"
block = a + "\n" + md + b
if a in text:
    text = text[:text.index(a)] + block + text[text.index(b) + len(b):]
else:
    text = text.rstrip("\n") + "\n\n## Parquet\n\n" + block + "\n"
open(doc, "w").write(text)
PY
    echo "wrote the parquet section of docs/benchmarks.md"
fi
cat "$md"
rm -f "$w"/py.parquet "$w"/out.parquet "$w"/out.cat
