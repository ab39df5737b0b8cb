# Hostile and broken input through build/elm-bake: every row of the bad-input
# checklist (../shared/notes/hardening.md), the confinement canary, resource
# limits (peak RSS), full and unwritable disks, signals, symlinked outputs.
# The inputs are generated at test time by tests/hostile/gen.py (see there);
# for each failing case: the exit code of cli/common.h, a message naming the
# file and the element, no output directory, no temp file, no canary byte.
. tests/cli/lib.inc

if ! command -v python3 >/dev/null 2>&1; then
    echo "SKIPPED: python3 not found: the hostile cases (tests/hostile/gen.py) did not run" >&2
    [ -n "$CI" ] && bad "python3 is required in CI"
    summary hostile
    exit
fi
G=$T/g
python3 tests/hostile/gen.py "$G" >"$T/gen.log" 2>&1 || { bad "gen.py failed"; cat "$T/gen.log" >&2; }
A=$G/assets
SECRET=$G/secret
MARKER=$(cat "$G/marker")
OUTS=$T/outs
mkdir -p "$OUTS"

# fixtures only the file system can make
mkdir "$A/sub"
mkfifo "$A/fifo.bin"
ln -s /dev/zero "$A/zero.bin"
ln -s ../secret/secret.bin "$A/link.bin"
ln -s ../secret/secret.png "$A/link.png"
ln -s ../secret "$A/linkdir"

writing_unnamed() {   # writing_unnamed PID DIR: PID's unnamed file in DIR that has data
    for l in /proc/$1/fd/*; do
        case $(readlink "$l" 2>/dev/null) in
        "$2/#"*" (deleted)"|"$2/"*" (deleted)") [ "$(stat -L -c %s "$l" 2>/dev/null || echo 0)" -gt 0 ] && echo "$l" && return ;;
        esac
    done
}

no_temps() {   # no elm temp file (".NAME.XXXXXX.tmp") anywhere under $T
    test -z "$(find "$T" -name '.*.tmp' 2>/dev/null)"
}

# ---- the generated cases: run from the canary's folder, so that a bare
# name resolved against the working directory would find secret.bin
while IFS='	' read -r name file want t1 t2 t3; do
    out=$OUTS/$name
    (cd "$SECRET" && exec timeout 20 "$BAKE" --size 16 -o "$out" "$A/$file") >"$T/out" 2>"$T/err"
    rc=$?
    if [ "$rc" -eq "$want" ]; then ok; else
        bad "$name: exit $rc, expected $want"; sed 's/^/  stderr: /' "$T/err" | head -3 >&2
    fi
    if [ "$want" -ne 0 ]; then
        for t in "$file" "$t1" "$t2" "$t3"; do
            [ -z "$t" ] && continue
            if grep -qF -- "$t" "$T/err"; then ok; else bad "$name: stderr lacks '$t'"; sed 's/^/  stderr: /' "$T/err" | head -3 >&2; fi
        done
        check "$name: no output directory" test ! -e "$out"
    else
        check "$name: one map written" test "$(ls -A "$out" 2>/dev/null | wc -l)" -eq 1
    fi
    check "$name: the canary is not in stderr" test "$(grep -c -- "$MARKER" "$T/err")" -eq 0
done <"$G/cases.tsv"
check "the cases ran" test "$(wc -l <"$G/cases.tsv")" -gt 80
check "no temp files after the cases" no_temps
check "no canary byte in any output" test -z "$(grep -rl -- "$MARKER" "$OUTS")"
check "\$(touch pwned) ran nothing" test ! -e "$A/pwned" -a ! -e "$SECRET/pwned" -a ! -e pwned -a ! -e "$A/pwned).bin"

# ---- confinement, proven by the system calls: the canary is never opened
if command -v strace >/dev/null 2>&1 && strace -qq -o "$T/probe" -e trace=execve true 2>/dev/null &&
    grep -q execve "$T/probe"; then
    for c in uri-dotdot uri-pct-dotdot uri-absolute uri-pct-absolute uri-file-scheme uri-symlink-escape \
             uri-symlink-dir-escape uri-cwd-only image-uri-dotdot image-uri-symlink-escape image-uri-cwd-only; do
        (cd "$SECRET" && exec strace -f -qq -o "$T/trace" -e trace=open,openat,openat2,creat,execve \
            "$BAKE" --size 16 -o "$OUTS/strace-$c" "$A/$c.gltf") >/dev/null 2>&1
        check "$c: secret.* never opened" test -z "$(grep 'secret\.\(bin\|png\)' "$T/trace" | grep -v '= -1 E')"
        check "$c: nothing executed but elm-bake" test "$(grep -c 'execve(' "$T/trace")" -eq 1
    done
else
    echo "SKIPPED: strace not installed or not permitted: confinement checked by exit codes and the canary only" >&2
fi

# ---- light definition files (file:line:column messages)
while IFS='	' read -r name file want t1 t2; do
    out=$OUTS/$name
    run timeout 20 "$BAKE" --size 16 --lights "$A/$file" -o "$out" "$A/ok.gltf"
    if [ "$last_rc" -eq "$want" ]; then ok; else bad "$name: exit $last_rc, expected $want"; sed 's/^/  stderr: /' "$T/err" | head -3 >&2; fi
    for t in "$file:" "$t1" "$t2"; do
        [ -z "$t" ] && continue
        expect_err "$t"
    done
    check "$name: no output directory" test ! -e "$out"
done <"$G/lights.tsv"

# ---- near/far on the command line
for a in "--near 0" "--near -1" "--far 0" "--near 5 --far 1" "--near 2 --far 2" "--near nan" "--far inf" "--near 1e999"; do
    # shellcheck disable=SC2086
    expect_rc 2 "$BAKE" $a -o "$OUTS/nearfar" "$A/ok.gltf"
    expect_err "--"
done
check "near/far: no output directory" test ! -e "$OUTS/nearfar"

# ---- peak memory: small files declaring huge sizes fail fast, in little memory
rss() {        # rss NAME FILE: peak RSS in MB of elm-bake FILE, into $T/rss
    python3 -c 'import resource, subprocess, sys
subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss // 1024)' "$BAKE" --size 16 -o "$OUTS/rss" "$2" >"$T/rss"
    echo "peak RSS $1: $(cat "$T/rss") MB"
    check "$1: peak RSS $(cat "$T/rss") MB < 200 MB" test "$(cat "$T/rss")" -lt 200
}
rss "65535^2 PNG (IHDR)" "$A/texture-65535-squared.gltf"
rss "15000^2 PNG, 120-byte stream" "$A/texture-15000-short-stream.gltf"
rss "15000^2 progressive JPEG, 1 KB" "$A/texture-jpeg-15000-short-stream.gltf"
rss "64737x8627 progressive JPEG" "$A/texture-jpeg-64737-wide.gltf"
rss "2^33 bufferless vertices" "$A/bufferless-2-33-vertices.gltf"
rss "60 million bufferless vertices" "$A/bufferless-60m-vertices.gltf"
rss "40 million bufferless instances" "$A/instances-40m-bufferless.gltf"
rss "1e15-byte buffer" "$A/buffer-1e15-bytes.gltf"
rss "100000-deep JSON" "$A/json-deep.gltf"

# ---- a light inside a closed box (valid). The box is double-sided: the
# map is the inside of the box and nothing else, every texel covered at
# the walls' depth (0.5 m; the ground, 1 m below the light, never shows),
# so the light reaches nothing outside the box.
expect_rc 0 "$BAKE" -v --size 16 --format exr-float -o "$OUTS/box.exr" "$A/light-in-box.gltf"
expect_err "1536 of 1536 texels covered"
far=$(sed -n 's/.* far \([0-9.e+-]*\);.*/\1/p' "$T/err")
check "light in a box: far plane $far < 0.87 m (inside the box)" awk -v f="$far" 'BEGIN { exit !(f > 0 && f < 0.87) }'
# Single-sided box (valid, and a documented choice): doubleSided false means
# back faces do not exist (glTF), for the light as for a camera, so a light
# inside a box of outward-facing faces shines out onto the ground, exactly
# as elm-ref (tests/unit/test_stress.c) has it. The walls' back faces are
# not in the map; the ground 1 m below is.
expect_rc 0 "$BAKE" -v --size 16 --format exr-float -o "$OUTS/box1.exr" "$A/light-in-box-single-sided.gltf"
check "single-sided box: the light sees out (some, not all, texels covered)" \
    sh -c "grep -qE ' (2[0-9]{2}|[3-9][0-9]{2}|1[0-4][0-9]{2}) of 1536 texels covered' '$T/err'"

# ---- outputs: an unwritable directory, a full disk, /dev/full
have_mount=0
if [ "$(id -u)" -eq 0 ] && mkdir -p "$T/mnt" && mount -t tmpfs -o size=64k tmpfs "$T/mnt" 2>/dev/null; then
    have_mount=1
    trap 'umount "$T/mnt" "$T/ro" 2>/dev/null; rm -rf "$T"' EXIT
fi
if [ "$(id -u)" -ne 0 ]; then
    mkdir "$T/ro" && chmod 555 "$T/ro"
elif [ "$have_mount" -eq 1 ]; then
    mkdir -p "$T/ro" && mount -t tmpfs -o ro,size=64k tmpfs "$T/ro"
fi
if [ -d "$T/ro" ]; then
    expect_rc 4 "$BAKE" --size 16 -o "$T/ro/maps" "$A/ok.gltf"
    expect_err "$T/ro/maps"
    expect_rc 4 "$BAKE" --size 16 -o "$T/ro/spot.exr" "$A/ok.gltf"
    expect_err "$T/ro/spot.exr"
    check "read-only: nothing created" test -z "$(ls -A "$T/ro")"
else
    echo "SKIPPED: no read-only directory (root without mount): unwritable output not tested" >&2
fi
if [ "$have_mount" -eq 1 ]; then
    # a 64 KiB disk: the previous map (16^2) fits, a 256^2 float map does not
    expect_rc 0 "$BAKE" --size 16 -o "$T/mnt/spot.exr" "$A/ok.gltf"
    cp "$T/mnt/spot.exr" "$T/prev.exr"
    expect_rc 4 "$BAKE" --size 256 --format exr-float -o "$T/mnt/spot.exr" "$A/ok.gltf"
    expect_err "No space left on device"
    check "disk full: previous output intact" cmp -s "$T/mnt/spot.exr" "$T/prev.exr"
    check "disk full: no temp file" test "$(ls -A "$T/mnt")" = "spot.exr"
else
    echo "SKIPPED: cannot mount a small tmpfs: disk full tested with RLIMIT_FSIZE only" >&2
fi
# RLIMIT_FSIZE with SIGXFSZ ignored: writes fail with EFBIG
mkdir "$T/fsz"
cp "$T/prev.exr" "$T/fsz/spot.exr" 2>/dev/null || "$BAKE" -q --size 16 -o "$T/fsz/spot.exr" "$A/ok.gltf"
cp "$T/fsz/spot.exr" "$T/prev2.exr"
run sh -c "trap '' XFSZ; ulimit -f 16; exec '$BAKE' --size 256 --format exr-float -o '$T/fsz/spot.exr' '$A/ok.gltf'"
check "file size limit: exit 4 (got $last_rc)" test "$last_rc" -eq 4
expect_err "File too large"
check "file size limit: previous output intact" cmp -s "$T/fsz/spot.exr" "$T/prev2.exr"
check "file size limit: no temp file" test "$(ls -A "$T/fsz")" = "spot.exr"
# with SIGXFSZ at its default: elm-bake ignores it, so the same clean failure
run sh -c "ulimit -f 16; exec '$BAKE' --size 256 --format exr-float -o '$T/fsz/spot.exr' '$A/ok.gltf'"
check "SIGXFSZ at its default: exit 4 (got $last_rc)" test "$last_rc" -eq 4
check "SIGXFSZ at its default: no temp file" test "$(ls -A "$T/fsz")" = "spot.exr"
check "file size limit: previous output intact after SIGXFSZ" cmp -s "$T/fsz/spot.exr" "$T/prev2.exr"
if [ -w /dev/full ]; then
    expect_rc 4 sh -c "exec '$BAKE' --size 16 -o - '$A/ok.gltf' >/dev/full"
    expect_err "No space left on device"
fi

# ---- SIGINT in the middle of writing: the temp file goes, the old map stays
mkdir "$T/int"
"$BAKE" -q --size 16 -o "$T/int/spot.exr" "$A/ok.gltf"
cp "$T/int/spot.exr" "$T/prev3.exr"
caught=0
for size in 2048 4096; do
    "$BAKE" --size $size --format exr-float -j 1 -o "$T/int/spot.exr" "$A/ok.gltf" >/dev/null 2>"$T/err" &
    pid=$!
    i=0
    while [ $i -lt 3000 ] && kill -0 $pid 2>/dev/null; do
        tmp=$(find "$T/int" -name '.*.tmp' -size +0 2>/dev/null | head -n 1)
        # an unnamed (O_TMPFILE) temp: only the writer's descriptor shows it
        [ -z "$tmp" ] && tmp=$(writing_unnamed $pid "$T/int")
        if [ -n "$tmp" ]; then kill -INT $pid; caught=1; break; fi
        sleep 0.005; i=$((i + 1))
    done
    wait $pid; rc=$?
    [ $caught -eq 1 ] && break
    cp "$T/int/spot.exr" "$T/prev3.exr"     # it finished first: try a larger map
done
if [ $caught -eq 1 ]; then
    check "SIGINT mid-write: died by SIGINT (exit $rc)" test "$rc" -eq 130
    check "SIGINT mid-write: previous output intact" cmp -s "$T/int/spot.exr" "$T/prev3.exr"
    check "SIGINT mid-write: no temp file" test "$(ls -A "$T/int")" = "spot.exr"
else
    bad "SIGINT mid-write: never saw the temp file being written"
fi

# ---- an output that exists, or is a symlink: replaced, the target untouched
mkdir "$T/links"
printf 'TARGET' >"$T/links/target.exr"
ln -s target.exr "$T/links/spot.exr"
expect_rc 0 "$BAKE" --size 16 -o "$T/links/spot.exr" "$A/ok.gltf"
check "symlinked output replaced by a file" test -f "$T/links/spot.exr" -a ! -L "$T/links/spot.exr"
check "symlink target untouched" test "$(cat "$T/links/target.exr")" = "TARGET"
ln -s /nonexistent/elm-dangling "$T/links/dangling.exr"
expect_rc 0 "$BAKE" --size 16 -o "$T/links/dangling.exr" "$A/ok.gltf"
check "dangling symlink replaced, nothing created at its target" test -f "$T/links/dangling.exr" -a ! -e /nonexistent/elm-dangling
printf 'OLD' >"$T/links/old.exr"
ln "$T/links/old.exr" "$T/links/old-hardlink"
expect_rc 0 "$BAKE" --size 16 -o "$T/links/old.exr" "$A/ok.gltf"
check "existing output replaced (a new inode: hard links keep the old bytes)" test "$(cat "$T/links/old-hardlink")" = "OLD"
check "replaced output is an EXR" sh -c "head -c 4 '$T/links/old.exr' | od -An -tx1 | grep -q '76 2f 31 01'"
check "no temp files at the end" no_temps

[ "$have_mount" -eq 1 ] && umount "$T/mnt" 2>/dev/null
[ -d "$T/ro" ] && [ "$(id -u)" -eq 0 ] && umount "$T/ro" 2>/dev/null
summary hostile
