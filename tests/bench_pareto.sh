#!/bin/sh
# make bench (and make bench-quick, QUICK=1): elm's run time against its
# error, per scene and light, with the ray-cast reference as the baseline
# measured in the same run (build/elm-pareto does the measuring; see its
# header). Writes, into $RESULTS (default results/pareto, or
# build/bench/pareto-quick for QUICK=1):
#   pareto.csv      one row per (light, bake setting, filter)
#   pareto.md       per light: the reference's time, the default, the
#                   paper's setting and every point on a Pareto front
#   <scene>-<light>.png   error against time (2x2: mask mismatch and
#                   radiance error, against bake+apply and apply alone),
#                   the Pareto front joined, the default circled, the
#                   reference's time as a vertical line
# elm-pareto adds the paper's own pipeline (--pipeline paper) as its own
# series, format and filter "paper", at 256/512/1024; the full run also
# runs tests/bench_paper.sh (results/paper/).
# Times are medians of $RUNS runs (default 3). PLOT_ONLY=1 remakes the
# tables and plots from an existing pareto.csv.
B=${1:-build}
PARETO="$B/elm-pareto"
SHARED=${ELM_SHARED:-../shared}
S="$SHARED/scenes"
export MESA_SHADER_CACHE_DISABLE=true
if [ -n "$QUICK" ]; then
    RUNS=${RUNS:-3}
    OUT=${RESULTS:-$B/bench/pareto-quick}
else
    RUNS=${RUNS:-3}
    OUT=${RESULTS:-results/pareto}
fi
mkdir -p "$OUT"
csv="$OUT/pareto.csv"; md="$OUT/pareto.md"
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
[ -n "$PLOT_ONLY" ] || echo "scene,light,type,image,res,format,bias_c,bias_s,bias_a,filter,default,bake_s,write_s,read_s,bytes,apply_s,ref_build_s,ref_render_s,receivers,mismatch_pct,mismatch_out_pct,false_lit_pct,false_shadow_pct,false_lit_out_pct,false_shadow_out_pct,acne_pct,coverage_lost,peter_pan_px,peter_pan_texels,rel_rmse,rel_p99,rel_rmse_out,rel_p99_out,nan,pf_mask_total,pf_mask_apply,pf_rad_total,pf_rad_apply" >"$csv"

run() {  # tag, then elm-pareto arguments
    tag=$1; shift
    "$PARETO" --runs "$RUNS" --tag "$tag" --csv "$csv" --tmp "$tmp" "$@" 2>"$tmp/log" || {
        echo "bench_pareto: $tag failed:" >&2; cat "$tmp/log" >&2; exit 1; }
    grep -E "reference|default" "$tmp/log" | sed 's/^elm-pareto: /  /'
}

start=$(date +%s)
if [ -n "$PLOT_ONLY" ]; then
    :   # tables and plots from an existing pareto.csv
elif [ -n "$QUICK" ]; then
    run room --light Spot --size 320 --res 256,512,1024 --formats png8,exr --format-res 1024 \
        --biases 0:0:0,0.5:1:0 --filters nearest,pcf1 samples/room.gltf
else
    run room --size 640 samples/room.gltf
    run stage-spot --builtin spot --size 640 --eye 4,3.5,5 --target 0,0.4,-0.5 --fov 45
    run stage-sun --builtin sun --size 640 --eye 4,3.5,5 --target 0,0.4,-0.5 --fov 45
    if [ -f "$S/INDEX.md" ]; then
        run toycar --size 640 --camera Camera001 --lights tests/bench/toycar-lights.json \
            "$S/ToyCar/glTF/ToyCar.gltf"
        run spheres --size 640 --eye 0.003,0.0045,0.011 --target 0.003,0.003,0 --fov 40 \
            --lights tests/bench/spheres-lights.json \
            "$S/MetalRoughSpheresNoTextures/glTF-Binary/MetalRoughSpheresNoTextures.glb"
    else
        echo "bench_pareto: SKIPPED ToyCar and MetalRoughSpheresNoTextures: $S not found" >&2
    fi
fi
secs=$(( $(date +%s) - start ))

# ---- markdown: per light, the reference, the default, the paper's
# setting (png8, nearest, 1024) and the Pareto points ----
awk -F, -v runs="$RUNS" -v secs="$secs" -v cpus="$(nproc)" -v date="$(date -u +%Y-%m-%d)" '
function fmtb(b) { return b >= 1048576 ? sprintf("%.1f MiB", b / 1048576) : sprintf("%.0f KiB", b / 1024) }
NR == 1 { next }
{
    key = $1 "/" $2
    if (!(key in seen)) { seen[key] = 1; order[++nk] = key; ref[key] = sprintf("%.4f s build + %.4f s render", $17, $18); typ[key] = $3; img[key] = $4 }
    star = ""
    if ($35) star = star "T"; if ($36) star = star "A"; if ($37) star = star "t"; if ($38) star = star "a"
    paper = ($5 == 1024 && $6 == "png8" && $10 == "nearest" && $7 == 0.5 && $8 == 1 && $9 == 0)
    pp = ($6 == "paper")
    if (!(star != "" || $11 || paper || pp)) next
    tag = $11 ? " **default**" : (pp ? " **paper pipeline**" : (paper ? " paper" : ""))
    line = sprintf("| %s | %s | %s,%s,%s | %s%s | %.3f | %.3f | %s | %.4f | %.3f | %.3f | %.3f | %.3f | %.3f | %.2f | %.4f | %.3f | %s |",
        $5, $6, $7, $8, $9, $10, tag, $12, $13, fmtb($15), $16, $20, $21, $24, $25, $26, $29, $30, $31, star)
    rows[key] = rows[key] line "\n"
}
END {
    printf "# Time against error (%s, %s CPUs, llvmpipe + Embree on the same CPUs, medians of %s runs, %d s)\n\n", date, cpus, runs, secs
    print "Columns: bake = elm_bake_run (GL render + readback + encode), write = the ELM file, apply ="
    print "elm_final_pass_render for one camera (G-buffer + lookups); mask % = shadow-mask mismatch over"
    print "receivers, out = outside the 1-pixel band along the reference'\''s shadow edges; FL/FS = false-lit /"
    print "false-shadow outside the band; acne %; PP = peter-panning (99th percentile, light-map texels);"
    print "relRMSE and p99 = radiance error on lit pixels. Pareto: T = front of (bake+write+read+apply, mask"
    print "out), A = (apply, mask out), t = (total, relRMSE), a = (apply, relRMSE). The reference ray-casts"
    print "the same image: its time is the baseline. The full sweep is in pareto.csv.\n"
    for (i = 1; i <= nk; i++) {
        k = order[i]
        printf "## %s (%s), %s image; reference: %s\n\n", k, typ[k], img[k], ref[k]
        print "| res | depth | bias c,s,a | filter | bake s | write s | file | apply s | mask % | out % | FL out % | FS out % | acne % | PP texels | relRMSE | p99 | Pareto |"
        print "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
        printf "%s\n", rows[k]
    }
}' "$csv" >"$md"

# ---- plots ----
if command -v gnuplot >/dev/null 2>&1; then
    awk -F, 'NR > 1 { print $1 "," $2 }' "$csv" | sort -u | while IFS=, read -r scene light; do
        name=$(echo "$scene-$light" | tr -c 'A-Za-z0-9_.\n-' '_')
        d="$tmp/$name"
        awk -F, -v s="$scene" -v l="$light" 'NR > 1 && $1 == s && $2 == l' "$csv" >"$d.all"
        # x, y per panel; fronts sorted by time
        awk -F, '{ print $12 + $13 + $14 + $16, ($21 > 0 ? $21 : 1e-4), $11, ($6 == "paper") }' "$d.all" >"$d.p1"
        awk -F, '{ print $16, ($21 > 0 ? $21 : 1e-4), $11, ($6 == "paper") }' "$d.all" >"$d.p2"
        awk -F, '{ print $12 + $13 + $14 + $16, ($30 > 0 ? $30 : 1e-5), $11, ($6 == "paper") }' "$d.all" >"$d.p3"
        awk -F, '{ print $16, ($30 > 0 ? $30 : 1e-5), $11, ($6 == "paper") }' "$d.all" >"$d.p4"
        awk -F, '$35 { print $12 + $13 + $14 + $16, ($21 > 0 ? $21 : 1e-4) }' "$d.all" | sort -g >"$d.f1"
        awk -F, '$36 { print $16, ($21 > 0 ? $21 : 1e-4) }' "$d.all" | sort -g >"$d.f2"
        awk -F, '$37 { print $12 + $13 + $14 + $16, ($30 > 0 ? $30 : 1e-5) }' "$d.all" | sort -g >"$d.f3"
        awk -F, '$38 { print $16, ($30 > 0 ? $30 : 1e-5) }' "$d.all" | sort -g >"$d.f4"
        rb=$(awk -F, 'NR == 1 { print $17 + $18 }' "$d.all")
        rr=$(awk -F, 'NR == 1 { print $18 }' "$d.all")
        gnuplot <<EOF 2>"$tmp/gp.err" || { echo "bench_pareto: gnuplot failed for $name" >&2; cat "$tmp/gp.err" >&2; }
set terminal pngcairo size 1400,1000 font ",11"
set output "$OUT/$name.png"
set datafile separator " "
set multiplot layout 2,2 title "$scene / $light: elm against the Embree reference (same image, same CPUs)"
set logscale xy
set grid
set key top right
set style line 1 lc rgb "#4477aa" pt 7 ps 0.8
set style line 2 lc rgb "#cc3311" lw 2 pt 5 ps 1.2
set style line 3 lc rgb "#000000" pt 6 ps 3 lw 2
set style line 4 lc rgb "#ee7733" pt 9 ps 1.6
set xlabel "bake + write + read + apply, one camera (s)"
set ylabel "shadow-mask mismatch outside the edge band (%)"
set arrow 1 from $rb, graph 0 to $rb, graph 1 nohead dt 2 lc rgb "#228833" lw 2
set label 1 "reference (build+render)" at $rb, graph 0.95 rotate by 90 right offset -1,0 tc rgb "#228833"
plot "$d.p1" u 1:2 ls 1 t "settings", "$d.f1" u 1:2 w lp ls 2 t "Pareto front", "$d.p1" u (\$3 > 0 ? \$1 : 1/0):2 ls 3 t "default", "$d.p1" u (\$4 > 0 ? \$1 : 1/0):2 ls 4 t "the paper's pipeline (--pipeline paper)"
set xlabel "apply only, per camera (s)"
set arrow 1 from $rr, graph 0 to $rr, graph 1 nohead dt 2 lc rgb "#228833" lw 2
set label 1 "reference render" at $rr, graph 0.95 rotate by 90 right offset -1,0 tc rgb "#228833"
plot "$d.p2" u 1:2 ls 1 t "settings", "$d.f2" u 1:2 w lp ls 2 t "Pareto front", "$d.p2" u (\$3 > 0 ? \$1 : 1/0):2 ls 3 t "default", "$d.p2" u (\$4 > 0 ? \$1 : 1/0):2 ls 4 t "the paper's pipeline (--pipeline paper)"
set xlabel "bake + write + read + apply, one camera (s)"
set ylabel "radiance relative RMSE (lit pixels)"
set arrow 1 from $rb, graph 0 to $rb, graph 1 nohead dt 2 lc rgb "#228833" lw 2
set label 1 "reference (build+render)" at $rb, graph 0.95 rotate by 90 right offset -1,0 tc rgb "#228833"
plot "$d.p3" u 1:2 ls 1 t "settings", "$d.f3" u 1:2 w lp ls 2 t "Pareto front", "$d.p3" u (\$3 > 0 ? \$1 : 1/0):2 ls 3 t "default", "$d.p3" u (\$4 > 0 ? \$1 : 1/0):2 ls 4 t "the paper's pipeline (--pipeline paper)"
set xlabel "apply only, per camera (s)"
set arrow 1 from $rr, graph 0 to $rr, graph 1 nohead dt 2 lc rgb "#228833" lw 2
set label 1 "reference render" at $rr, graph 0.95 rotate by 90 right offset -1,0 tc rgb "#228833"
plot "$d.p4" u 1:2 ls 1 t "settings", "$d.f4" u 1:2 w lp ls 2 t "Pareto front", "$d.p4" u (\$3 > 0 ? \$1 : 1/0):2 ls 3 t "default", "$d.p4" u (\$4 > 0 ? \$1 : 1/0):2 ls 4 t "the paper's pipeline (--pipeline paper)"
unset multiplot
EOF
    done
else
    echo "bench_pareto: SKIPPED plots: gnuplot not installed" >&2
fi
echo "bench_pareto: wrote $md, $csv and the plots in $OUT ($secs s)"
# the paper's 8-bit depth against the depth range (results/paper/)
if [ -z "$QUICK" ] && [ -z "$PLOT_ONLY" ]; then
    sh tests/bench_paper.sh "$B" || exit 1
fi
