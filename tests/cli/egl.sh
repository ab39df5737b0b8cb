# CLI tests of the OpenGL back ends (--gl, ELM_GL; core/context.c): the
# same scene baked and applied through OSMesa and through EGL gives the
# same bytes (both run Mesa's llvmpipe here; the paper pipeline's
# framebuffer is an EGL pbuffer, a window-system buffer like OSMesa's, so
# that edge pixels are rasterised alike too). Where EGL cannot make a
# context the EGL cases are skipped with a message; in CI (CI=1) that fails.
. tests/cli/lib.inc
APPLY="$B/elm-apply"
ROOM=samples/room.gltf

# --- usage ---
expect_rc 2 "$BAKE" --gl vulkan -o "$T/x/" $ROOM
expect_err "--gl: unknown OpenGL back end 'vulkan' (osmesa, egl, auto)"
run env ELM_GL=glide "$BAKE" -o "$T/x/" $ROOM
check "ELM_GL=glide: exit 2 ($last_rc)" test "$last_rc" -eq 2
expect_err "ELM_GL: unknown OpenGL back end 'glide'"
expect_rc 2 "$APPLY" --gl glx -o "$T/x.png" $ROOM "$T/none.exr"
expect_err "--gl: unknown OpenGL back end 'glx'"
check "nothing written by usage errors" test ! -e "$T/x" -a ! -e "$T/x.png"
expect_rc 0 "$BAKE" --help
expect_out "--gl API"

# --- auto is OSMesa (measured faster to a context: tests/bench_speed.sh) ---
expect_rc 0 "$BAKE" -v --light Spot --size 64 -o "$T/auto/" $ROOM
expect_err "GL: OSMesa, llvmpipe"
run env ELM_GL=osmesa "$BAKE" -v --light Spot --size 64 -o "$T/envo/" $ROOM
expect_err "GL: OSMesa, llvmpipe"

# --- is EGL there? ---
run "$BAKE" -v --gl egl --light Spot --size 64 -o "$T/probe/" $ROOM
if [ "$last_rc" -ne 0 ]; then
    echo "SKIPPED: EGL cannot make an OpenGL context on this machine (elm-bake --gl egl: exit $last_rc):" >&2
    sed 's/^/  /' "$T/err" >&2
    [ -n "$CI" ] && bad "EGL is required in CI"
    summary egl
    exit $?
fi
ok
expect_err "GL: EGL (surfaceless), llvmpipe"
expect_err "4.5 (Core Profile)"
run env ELM_GL=egl "$BAKE" -v --light Spot --size 64 -o "$T/enve/" $ROOM
expect_err "GL: EGL (surfaceless)"
# --gl wins over ELM_GL
run env ELM_GL=egl "$BAKE" -v --gl osmesa --light Spot --size 64 -o "$T/envw/" $ROOM
expect_err "GL: OSMesa"

# same_dir A B WHAT: every file of A is byte-identical to B's
same_dir() {
    n=0
    for f in "$1"/*; do
        n=$((n + 1))
        cmp -s "$f" "$2/$(basename "$f")" || { echo "  differs: $f $2/$(basename "$f")" >&2; return 1; }
    done
    [ "$n" -gt 0 ] && [ "$n" -eq "$(ls "$2" | wc -l)" ]
}

# --- elm's pipeline: a spot (textured room) and a point light's cube ---
for gl in osmesa egl; do
    expect_rc 0 "$BAKE" --gl $gl --size 256 -o "$T/m-$gl/" $ROOM
    expect_rc 0 "$APPLY" --gl $gl --size 240x160 --masks "$T/k-$gl" -o "$T/f-$gl.exr" $ROOM "$T/m-$gl"/*.exr
    expect_rc 0 "$APPLY" --gl $gl --size 240x160 -o "$T/f-$gl.png" $ROOM "$T/m-$gl"/*.exr
done
check "elm maps: OSMesa and EGL byte-identical" same_dir "$T/m-osmesa" "$T/m-egl"
check "elm frame (EXR): OSMesa and EGL byte-identical" cmp "$T/f-osmesa.exr" "$T/f-egl.exr"
check "elm frame (PNG): OSMesa and EGL byte-identical" cmp "$T/f-osmesa.png" "$T/f-egl.png"
check "elm masks: OSMesa and EGL byte-identical" same_dir "$T/k-osmesa" "$T/k-egl"
check "the maps cover something" test "$(wc -c <"$T/m-egl/Bulb.exr")" -gt 10000

# --- the paper's pipeline (compatibility profile, 8-bit framebuffer) ---
for gl in osmesa egl; do
    expect_rc 0 "$BAKE" --gl $gl --pipeline paper --size 256 -o "$T/pm-$gl/" $ROOM
    expect_rc 0 "$APPLY" -v --gl $gl --pipeline paper --size 240x160 --masks "$T/pk-$gl" -o "$T/pf-$gl.exr" \
        $ROOM "$T/pm-$gl"/*.exr
done
expect_err "GL (paper pipeline): EGL (surfaceless), llvmpipe"
check "paper maps: OSMesa and EGL byte-identical" same_dir "$T/pm-osmesa" "$T/pm-egl"
check "paper frame: OSMesa and EGL byte-identical" cmp "$T/pf-osmesa.exr" "$T/pf-egl.exr"
check "paper masks: OSMesa and EGL byte-identical" same_dir "$T/pk-osmesa" "$T/pk-egl"

# --- third-party scenes: Box (untextured) and BoxTextured, a sun ---
if have_shared; then
    cat >"$T/sun.json" <<'EOJ'
{ "lights": [ { "name": "Sun", "type": "directional", "intensity": 3, "direction": [0.3, -1, -0.5] } ] }
EOJ
    for s in Box BoxTextured; do
        for gl in osmesa egl; do
            expect_rc 0 "$BAKE" --gl $gl --lights "$T/sun.json" --size 256 -o "$T/$s-$gl/" "$SCENES/$s/glTF/$s.gltf"
        done
        check "$s: OSMesa and EGL maps byte-identical" same_dir "$T/$s-osmesa" "$T/$s-egl"
    done
fi
summary egl
