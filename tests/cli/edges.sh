# CLI tests of elm-apply --edges: the option, its errors, the helper
# module (elm-edges.so) and exactness against elm-ref on the sample room.
. tests/cli/lib.inc
APPLY="$B/elm-apply"
REF="$B/elm-ref"
ROOM=samples/room.gltf

expect_rc 0 "$BAKE" --size 256 -o "$T/maps" $ROOM
M="$T/maps/Spot.exr $T/maps/Bulb.exr"

# --- the option ---
expect_rc 2 "$APPLY" --edges bogus -o "$T/f.exr" $ROOM $M
expect_err "--edges: need map or exact, not 'bogus'"
expect_rc 0 "$APPLY" -h
expect_out "--edges E"
expect_rc 0 "$APPLY" --size 160x120 -o "$T/default.exr" $ROOM $M
expect_rc 0 "$APPLY" --edges map --size 160x120 -o "$T/map.exr" $ROOM $M
check "--edges map is the default" cmp -s "$T/default.exr" "$T/map.exr"
check "elm-apply does not link Embree" sh -c "! ldd '$APPLY' | grep -q embree"

# --- exact: the masks equal elm-ref's, edge band included ---
for f in pcf:0 pcf:2 nearest; do
    expect_rc 0 "$APPLY" -v --edges exact --filter $f --size 240x160 --masks "$T/x-$f" -o "$T/x.exr" $ROOM $M
    expect_err "ambiguous lookups resolved with"
    expect_rc 0 "$APPLY" --filter $f --size 240x160 --masks "$T/d-$f" -o "$T/d.exr" $ROOM $M
done
expect_rc 0 "$REF" --size 240x160 --masks "$T/r" -o "$T/r.exr" $ROOM
for l in Spot Bulb; do
    for f in pcf:0 pcf:2 nearest; do
        set -- $("$B/elm-maskdiff" "$T/x-$f/$l.png" "$T/r/$l.png")
        check "$l $f: --edges exact masks = elm-ref's ($1 of $2 differ)" test "$1" -eq 0 -a "$2" -gt 10000
        set -- $("$B/elm-maskdiff" "$T/d-$f/$l.png" "$T/r/$l.png")
        check "$l $f: the default differs from elm-ref in the band ($1 of $2)" test "$1" -gt 0
    done
done

# --- errors ---
# a map whose light the scene lacks: no ray can be cast towards it
cat >"$T/lights.json" <<'JSON'
{ "lights": [ { "name": "Extra", "type": "point", "position": [0, 2, 0], "intensity": 5 } ] }
JSON
expect_rc 0 "$BAKE" --lights "$T/lights.json" --light Extra --size 64 -o "$T/extra/" $ROOM
expect_rc 3 "$APPLY" --edges exact -o "$T/f.exr" $ROOM "$T/extra/Extra.exr"
expect_err "light \"Extra\" is not in the scene: --edges exact"
check "no output after an error" test ! -e "$T/f.exr"
expect_rc 0 "$APPLY" --edges exact --lights "$T/lights.json" --size 64x48 -o "$T/f.exr" $ROOM "$T/extra/Extra.exr"

# the helper missing: a copy of elm-apply with no elm-edges.so near it
# (elm-oiio.so, for the room's textures, named by its variable)
mkdir -p "$T/bin"
cp "$APPLY" "$T/bin/elm-apply"
export ELM_OIIO_PATH="$B/elm-oiio.so"
expect_rc 0 "$T/bin/elm-apply" --size 64x48 -o "$T/f2.exr" $ROOM $M
if [ -e /usr/local/lib/elm/elm-edges.so ]; then
    echo "SKIPPED: /usr/local/lib/elm/elm-edges.so is installed: the missing-helper case did not run" >&2
else
    expect_rc 1 "$T/bin/elm-apply" --edges exact --size 64x48 -o "$T/f3.exr" $ROOM $M
    expect_err "--edges exact: cannot load elm-edges.so (the Embree ray caster)"
    check "no output without the helper" test ! -e "$T/f3.exr"
    # the wrong module under the helper's name
    ELM_EDGES_PATH="$B/elm-oiio.so" expect_rc 1 "$T/bin/elm-apply" --edges exact -o "$T/f3.exr" $ROOM $M
    expect_err "elm-edges.so is not this elm-apply's"
    # a helper of another build of elm (an older install found first):
    # refused by its elm_build_id, before anything of it is called
    cat >"$T/fake.c" <<'EOC'
const char *elm_build_id(void) { return "000000000000"; }
void *elm_edges_entry(void) { return 0; }
EOC
    if ${CC:-cc} -shared -fPIC -o "$T/fake-edges.so" "$T/fake.c" 2>"$T/cc.err"; then
        ELM_EDGES_PATH="$T/fake-edges.so" expect_rc 1 "$T/bin/elm-apply" --edges exact -o "$T/f3.exr" $ROOM $M
        expect_err "fake-edges.so is from another build of elm (build 000000000000; this program is build "
        check "no output from a helper of another build" test ! -e "$T/f3.exr"
    else
        bad "cc cannot build a shared object: $(cat "$T/cc.err")"
    fi
    # ELM_EDGES_PATH finds it
    ELM_EDGES_PATH="$B/elm-edges.so" expect_rc 0 "$T/bin/elm-apply" --edges exact --size 64x48 -o "$T/f3.exr" $ROOM $M
fi

summary edges
