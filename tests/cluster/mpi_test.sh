#!/usr/bin/env bash
# qlift under mpirun (README "On a cluster"): every sharded job bitwise the one-process run, and
# all or nothing when a rank fails.
#
#   tests/cluster/mpi_test.sh QLIFT MPIRUN DATA_DIR bitwise-transforms|bitwise-others|failures
#
# bitwise-*: each job at -np 1, and 2 and 3 ranks with 1 and 2 threads each, against the plain run
#   (the jobs sharded by the same code as another's at two of those set-ups only):
#   h5diff --follow-symlinks of the archives (every clip's datasets and attributes, the root's),
#   cmp of the feature tables, diff -r of the exported BVH folders; a sharded OUT is also read
#   back by qlift info and repacked into one file equal to the plain one.
# failures: a corrupted BVH on one rank (import --strict) leaves nothing (no OUT, no OUT.shards,
#   no staging folder) and says which rank, file and line; a killed rank leaves nothing; a shard
#   removed from a sharded input is a one-line error naming the link; --force replaces a sharded
#   OUT as a whole (under mpirun, and from one process: its OUT.shards/ removed); an OUT that
#   exists is refused before any work.
set -euo pipefail
q=$1 mpirun=$2 data=$3 mode=$4
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
fail() { echo "FAIL: $*" >&2; exit 1; }
run() { "$mpirun" --oversubscribe -np "$1" "${@:2}"; }

# Inputs: the bundled clips and copies of them under other names (5 clips: uneven over 2 and 3 ranks).
mkdir in
cp "$data/louise.bvh" "$data/cmu_131_03.bvh" in/
cp "$data/louise.bvh" in/louise_b.bvh
cp "$data/cmu_131_03.bvh" in/cmu_c.bvh
head -c 40000 "$data/louise.bvh" > in/louise_short.bvh
# the short copy is cut mid-line: drop its last line and fix its frame count
python3 - in/louise_short.bvh <<'PY'
import sys, re
p = sys.argv[1]
text = open(p).read().rsplit("\n", 1)[0]
head, motion = text.split("MOTION\n", 1)
lines = motion.split("\n")
frames = len(lines) - 2
lines[0] = "Frames: %d" % frames
open(p, "w").write(head + "MOTION\n" + "\n".join(lines) + "\n")
PY
"$q" import in a.h5 > /dev/null 2>&1 || fail "plain import"
leftovers() {  # nothing of OUT may be left: $1 is OUT
    local out=$1
    [ ! -e "$out" ] || fail "$out left behind"
    [ ! -e "$out.shards" ] || fail "$out.shards left behind"
    if ls -a | grep -q "^\.$(basename "$out")\."; then ls -a >&2; fail "a temporary of $out left behind"; fi
}

same_archive() {  # $1 plain, $2 sharded or plain: bitwise the same clips
    h5diff --follow-symlinks "$1" "$2" > diff.txt 2>&1 || { cat diff.txt >&2; fail "$2 differs from $1"; }
}

# check NAME KIND COMMAND IN OPTIONS...: `qlift COMMAND IN OUT OPTIONS...` plain, then under mpirun at several sizes and thread counts.
check() {
    local name=$1; shift
    local kind=$1; shift  # archive | csv | h5table | folder
    local out_plain="p_$name"
    [ "$kind" = csv ] && out_plain="$out_plain.csv"
    [ "$kind" = archive ] || [ "$kind" = h5table ] && out_plain="$out_plain.h5"
    "$q" "$1" "$2" "$out_plain" "${@:3}" > /dev/null 2>&1 || fail "plain $name"
    for setup in $setups; do
            local np=${setup%:*} t=${setup#*:}
            local out="m_${name}_${np}_${t}"
            [ "$kind" = csv ] && out="$out.csv"
            [ "$kind" = archive ] || [ "$kind" = h5table ] && out="$out.h5"
            run "$np" "$q" "$1" "$2" "$out" "${@:3}" --threads "$t" > log.txt 2>&1 || { cat log.txt >&2; fail "mpirun -np $np $name --threads $t"; }
            case $kind in
                archive)
                    same_archive "$out_plain" "$out"
                    if [ "$np" -gt 1 ]; then
                        [ -d "$out.shards" ] || fail "$out: no $out.shards"
                        "$q" info "$out" > /dev/null || fail "qlift info $out"
                    fi ;;
                csv) cmp "$out_plain" "$out" || fail "$out differs from $out_plain" ;;
                h5table) h5diff "$out_plain" "$out" > /dev/null || fail "$out differs from $out_plain" ;;
                folder) diff -r "$out_plain" "$out" > /dev/null || fail "$out differs from $out_plain" ;;
            esac
    done
    echo "ok: $name bitwise at (ranks:threads) $setups"
}
# -np 1 is the plain path (whose thread counts the rest of the suite covers); the jobs whose
# sharding is the same code as another's run the short list.
all_setups="1:1 2:1 2:2 3:1 3:2"
short_setups="2:2 3:1"
setups=$all_setups

case $mode in
bitwise-transforms)
    check decompose archive decompose a.h5 --levels 4 --scheme haar
    # a sharded input, read through its links by every rank
    setups=$short_setups
    check reconstruct archive reconstruct m_decompose_3_1.h5
    setups=$all_setups
    check denoise archive denoise a.h5
    check denoise_zero archive denoise a.h5 --scheme linear --levels 3 --zero 1 --block-frames 700
    # the one-file copy of a sharded archive: the same clips as the plain run, no external link
    "$q" repack m_decompose_3_2.h5 one.h5 > /dev/null || fail "repack"
    same_archive p_decompose.h5 one.h5
    rm -rf m_decompose_3_2.h5.shards
    same_archive p_decompose.h5 one.h5
    echo "ok: repack of a sharded archive is self-contained and bitwise the plain run"
    ;;
bitwise-others)
    check import archive import in
    setups=$short_setups
    check resample archive resample a.h5 --rate 45
    check compress archive compress a.h5 --precision 0.01
    setups=$all_setups
    check features_csv csv features a.h5 --clip=louise_short --clip=louise --clip=louise_b
    setups=$short_setups
    check features_h5 h5table features a.h5 --window 1 --hop 0.5 --clip=cmu_c --clip=cmu_131_03
    setups=$short_setups
    check export folder export a.h5
    ;;
failures)
    # A corrupted BVH among the inputs (one rank's): with --strict the run fails, nothing is left.
    mkdir bad
    cp in/*.bvh bad/
    sed -i '200s/.*/1 2 x/' bad/cmu_c.bvh
    if run 3 "$q" import bad bad.h5 --strict > out.txt 2> err.txt; then fail "import of a corrupted BVH succeeded"; fi
    leftovers bad.h5
    grep -q "^qlift: error: rank [0-2] of 3: .*cmu_c.bvh:200" err.txt || { cat err.txt >&2; fail "the error names no rank, file and line"; }
    [ "$(grep -c '^qlift: error' err.txt)" = 1 ] || { cat err.txt >&2; fail "not one error line"; }
    echo "ok: a corrupted BVH on one rank leaves nothing: $(grep '^qlift: error' err.txt)"
    # Without --strict it is skipped, as in one process (exit 2), and the rest imported.
    set +e; run 3 "$q" import bad skip.h5 > out.txt 2> err.txt; rc=$?; set -e
    [ "$rc" = 2 ] || { cat err.txt >&2; fail "import with a bad file: exit $rc, expected 2"; }
    grep -q "imported 4 clips.*skipped 1 bad file" out.txt || { cat out.txt >&2; fail "the summary"; }
    # A rank killed mid-run: every rank stops, nothing is left.
    if run 3 sh -c 'if [ "$OMPI_COMM_WORLD_RANK" = 1 ]; then kill -KILL $$; fi; exec "$0" "$@"' "$q" \
        denoise a.h5 killed.h5 > out.txt 2> err.txt; then fail "a run with a killed rank succeeded"; fi
    sleep 0.5
    leftovers killed.h5
    echo "ok: a killed rank leaves nothing"
    # A shard removed from a sharded input: one line naming the link that dangles.
    run 3 "$q" decompose a.h5 sh.h5 --levels 3 > /dev/null 2>&1 || fail "sharded decompose"
    rm sh.h5.shards/1.h5
    if "$q" reconstruct sh.h5 r.h5 > out.txt 2> err.txt; then fail "a missing shard was not noticed"; fi
    [ "$(wc -l < err.txt)" = 1 ] || { cat err.txt >&2; fail "not one line"; }
    grep -q "^qlift: error: sh.h5: .*external link .*sh.h5.shards/1.h5.*dangles" err.txt || { cat err.txt >&2; fail "the line"; }
    leftovers r.h5
    if run 2 "$q" reconstruct sh.h5 r.h5 > out.txt 2> err.txt; then fail "a missing shard was not noticed (mpirun)"; fi
    [ "$(grep -c '^qlift: error' err.txt)" = 1 ] || { cat err.txt >&2; fail "not one error line (mpirun)"; }
    grep -q "sh.h5.shards/1.h5.*dangles" err.txt || { cat err.txt >&2; fail "the line (mpirun)"; }
    leftovers r.h5
    echo "ok: a shard removed: $(cat err.txt | grep '^qlift: error')"
    # Clips of two skeletons, one on each rank: refused as one process refuses them, nothing written.
    if run 2 "$q" features a.h5 two.csv --clip=louise --clip=cmu_c > out.txt 2> err.txt; then fail "two skeletons"; fi
    grep -q "^qlift: error: .*skeleton.*differs.*select clips of one skeleton with --clip" err.txt || { cat err.txt >&2; fail "the line"; }
    leftovers two.csv
    # denoise --report is one process's (each rank knows its own clips' faults only): refused.
    set +e; run 2 "$q" denoise a.h5 rep.h5 --report rep.csv > out.txt 2> err.txt; rc=$?; set -e
    [ "$rc" = 64 ] || { cat err.txt >&2; fail "--report under mpirun: exit $rc, expected 64"; }
    grep -q "^qlift: error: --report: not under mpirun" err.txt || { cat err.txt >&2; fail "the --report line"; }
    [ "$(grep -c '^qlift: error' err.txt)" = 1 ] || { cat err.txt >&2; fail "not one usage line"; }
    leftovers rep.h5
    # An existing OUT is refused (use --force); --force replaces a sharded OUT as a whole.
    run 3 "$q" decompose a.h5 f.h5 --levels 3 > /dev/null 2>&1 || fail "sharded decompose"
    if run 2 "$q" decompose a.h5 f.h5 --levels 2 > out.txt 2> err.txt; then fail "an existing OUT was replaced"; fi
    grep -q "^qlift: error: f.h5: exists (use --force to overwrite)$" err.txt || { cat err.txt >&2; fail "the line"; }
    run 2 "$q" decompose a.h5 f.h5 --levels 2 --force > /dev/null 2>&1 || fail "--force"
    [ "$(ls f.h5.shards)" = "$(printf '0.h5\n1.h5')" ] || { ls f.h5.shards >&2; fail "the old shards were kept"; }
    "$q" decompose a.h5 f1.h5 --levels 2 > /dev/null 2>&1
    same_archive f1.h5 f.h5
    ls -a | grep -q "^\.f\.h5" && fail "a temporary of f.h5 left behind"
    # One process with --force over the sharded OUT: a self-contained OUT, the old shards removed.
    "$q" decompose a.h5 f.h5 --levels 2 --force > /dev/null 2>&1 || fail "one-process --force over a sharded OUT"
    [ ! -e f.h5.shards ] || { ls -R f.h5.shards >&2; fail "one-process --force left the old f.h5.shards"; }
    same_archive f1.h5 f.h5
    ls -a | grep -q "^\.f\.h5" && fail "a temporary of f.h5 left behind"
    # ... and a plain OUT whose name has a shards folder beside it that it does not link to: kept.
    mkdir g.h5.shards && "$q" decompose a.h5 g.h5 --levels 2 > /dev/null 2>&1 && "$q" decompose a.h5 g.h5 --levels 2 --force > /dev/null 2>&1 || fail "--force over a plain OUT"
    [ -d g.h5.shards ] || fail "a folder the replaced OUT did not link to was removed"
    echo "ok: an existing OUT refused; --force replaces a sharded OUT whole, under mpirun and in one process"
    ;;
*) echo "unknown mode $mode" >&2; exit 64 ;;
esac
