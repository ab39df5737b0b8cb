# CLI tests of elm-ref --brdf: the option's values, Lambert (the default)
# unchanged byte for byte, the glTF material on a metal with normal maps.
. tests/cli/lib.inc
REF="$B/elm-ref"
ROOM=samples/room.gltf

expect_rc 2 "$REF" --brdf phong -o "$T/x.exr" $ROOM
expect_err "--brdf: need lambert or gltf, not 'phong'"
check "nothing written for a usage error" test ! -e "$T/x.exr"
expect_rc 0 "$REF" -h
expect_out "--brdf M"

expect_rc 0 "$REF" --size 96 -o "$T/default.exr" $ROOM
expect_rc 0 "$REF" --size 96 --brdf lambert -o "$T/lambert.exr" $ROOM
check "--brdf lambert is the default, byte for byte" cmp -s "$T/default.exr" "$T/lambert.exr"
expect_rc 0 "$REF" -v --size 96 --brdf gltf -o "$T/gltf.exr" $ROOM
expect_err "glTF metallic-roughness BRDF"
check "--brdf gltf renders something else" sh -c "! cmp -s '$T/default.exr' '$T/gltf.exr'"

# --layers: NAME.diffuse.EXT and NAME.specular.EXT beside the image, their
# sum the image (the room has no emissive surface; no --base term)
expect_rc 0 "$REF" --size 96 --brdf gltf --layers -o "$T/lay.exr" $ROOM
check "lay.diffuse.exr written" test -s "$T/lay.diffuse.exr"
check "lay.specular.exr written" test -s "$T/lay.specular.exr"
check "--layers does not change the image" cmp -s "$T/gltf.exr" "$T/lay.exr"
check "diffuse + specular = the image (oiiotool)" \
    oiiotool "$T/lay.diffuse.exr" "$T/lay.specular.exr" --add --ch R,G,B "$T/lay.exr" --ch R,G,B --diff --fail 1e-4 --failpercent 0
check "the specular layer is not empty" sh -c "oiiotool '$T/lay.specular.exr' --printstats | awk '/Stats Max/ { exit !(\$3 > 0) }'"
expect_rc 0 "$REF" --size 96 --layers -o "$T/lam.png" $ROOM
check "Lambert layers: PNG beside a PNG" test -s "$T/lam.diffuse.png" -a -s "$T/lam.specular.png"
check "Lambert: the specular layer is 0" sh -c "oiiotool '$T/lam.specular.png' --printstats | awk '/Stats Max/ { exit !(\$3 == 0 && \$4 == 0 && \$5 == 0) }'"
check "Lambert: the diffuse layer is not" sh -c "oiiotool '$T/lam.diffuse.png' --printstats | awk '/Stats Max/ { exit !(\$3 > 0) }'"
expect_rc 4 "$REF" --size 96 --layers -o "$T/no/such/x.exr" $ROOM
check "nothing written when the output cannot be" test ! -e "$T/no"

if have_shared; then
    # the lamp: metal, normal and metallic-roughness textures, file tangents
    LAMP="$SCENES/LightsPunctualLamp/glTF/LightsPunctualLamp.gltf"
    expect_rc 0 "$REF" --size 96x72 --eye 0,0.3,1 --target 0,0.2,0 -o "$T/lamp-l.png" "$LAMP"
    expect_rc 0 "$REF" --size 96x72 --eye 0,0.3,1 --target 0,0.2,0 --brdf gltf -o "$T/lamp-g.png" "$LAMP"
    check "the lamp's glTF image differs from its Lambert one" sh -c "! cmp -s '$T/lamp-l.png' '$T/lamp-g.png'"
    # ToyCar: generated tangents (no TANGENT in the file)
    TOY="$SCENES/ToyCar/glTF/ToyCar.gltf"
    expect_rc 0 "$REF" --size 64x48 --lights tests/bench/toycar-lights.json --brdf gltf -o "$T/toy.exr" "$TOY"
    check "toy.exr written" test -s "$T/toy.exr"
fi

summary ref_brdf
