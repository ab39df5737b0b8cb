# tests/bench/lib.inc: what the benchmark scripts share. Source it after
# setting BENCH (the script's name for messages) and tmp (a scratch dir).

# median of the numbers on stdin, one per line
median() { sort -g | awk '{a[NR]=$1} END {if (NR%2) print a[(NR+1)/2]; else print (a[NR/2]+a[NR/2+1])/2}'; }

# wall seconds of one run of "$@" (stdout discarded, stderr in $tmp/err);
# a failed run stops the benchmark with its stderr
time_cmd() {
    s=$(date +%s.%N); "$@" >/dev/null 2>"$tmp/err"; rc=$?; e=$(date +%s.%N)
    [ $rc -eq 0 ] || { echo "$BENCH: failed: $*" >&2; cat "$tmp/err" >&2; exit 1; }
    awk -v a="$e" -v b="$s" 'BEGIN {printf "%.4f\n", a - b}'
}
