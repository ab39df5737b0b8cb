# CLI tests of -v's time accounting. elm-bake: the "time:" line's named
# stages (start-up, load, context, upload, lights, commit, exit) add up to
# its total, the total is the wall time measured from outside the process,
# and each light's line (upload + setup + render + readback + encode +
# write) adds up to that light's seconds, which add up to the lights stage;
# each within a few per cent ("other" is what no stage names). elm-apply
# likewise: start-up, load, maps, setup, context, upload, cameras, commit
# and exit; each camera's line (map setup + framebuffer + render +
# readback + shade + write) and the cameras stage. A loaded machine can
# stretch one run anywhere, so a case passes when one of three runs holds.
. tests/cli/lib.inc
if ! command -v python3 >/dev/null 2>&1; then
    echo "SKIPPED: python3 not found: the -v time cases did not run" >&2
    [ -n "$CI" ] && bad "python3 required in CI"
    summary vtime
    exit $?
fi
ROOM=samples/room.gltf
# Under AddressSanitizer its start-up and exit-time leak scan run outside
# main, where no stage can see them (measured: 0.06-0.35 s a run): the
# total is then not compared with the outside wall time; the sums are.
VTIME_SAN=0
if ldd "$BAKE" 2>/dev/null | grep -q libasan; then
    VTIME_SAN=1
    echo "note: AddressSanitizer build: -v's total is not compared with the wall time measured outside" >&2
fi
export VTIME_SAN

# vtime_check bake|apply ARGS...: three runs of the command ARGS (bake: with -o $T/NAME/
# after it); checks the sums of its time line and of its unit lines
# (elm-bake: per light, elm-apply: per camera)
vtime_check() {
    python3 - "$@" <<'EOF'
import os, re, shutil, subprocess, sys, time
tool, cmd = sys.argv[1], sys.argv[2:]
if tool == 'bake':
    out = cmd.pop(0)
    need = ['start-up', 'load', 'context', 'upload', 'lights', 'commit', 'exit', 'other']
    unit, stage = r'light', 'lights'
    want = sorted(['upload', 'setup', 'render', 'readback', 'encode', 'write', 'other'])
else:
    out = None
    need = ['start-up', 'load', 'maps', 'setup', 'context', 'upload', 'cameras', 'commit', 'exit', 'other']
    unit, stage = r'camera', 'cameras'
    want = sorted(['map setup', 'framebuffer', 'render', 'readback', 'shade', 'write', 'other'])
S = r'([0-9]+\.[0-9]+) s'
def close(a, b, rel, ab):
    return abs(a - b) <= rel * max(a, b) + ab
for run in range(3):
    if out:
        shutil.rmtree(out, ignore_errors=True)
    t0 = time.monotonic()
    p = subprocess.run(cmd + (['-o', out + '/'] if out else []), stderr=subprocess.PIPE, text=True)
    wall = time.monotonic() - t0
    if p.returncode != 0:
        print('exit %d: %s' % (p.returncode, p.stderr[-400:]))
        sys.exit(1)
    lines = p.stderr.splitlines()
    tl = [l for l in lines if ': time: ' in l]
    m = tl and re.search(r'time: ' + S + ' in all = (.*)$', tl[-1])
    if not m:
        print('no "time: ... in all" line')
        sys.exit(1)
    total = float(m.group(1))
    st = dict((k, float(v)) for k, v in re.findall(r'([a-z-]+) ' + S, m.group(2)))
    if any(k not in st for k in need):
        print('time line lacks a stage: ' + tl[-1])
        sys.exit(1)
    named = sum(st[k] for k in need if k != 'other')
    units = []
    for l in lines:
        um = re.search(r': ' + unit + r' "[^"]*" \([^)]*\): ' + S + ' = (.*?);', l)
        if um:
            body = re.sub(r' \([a-z]+\)', '', um.group(2))
            parts = dict((k.strip(), float(v)) for k, v in re.findall(r'([a-z][a-z ]*) ' + S, body))
            units.append((float(um.group(1)), parts))
    if not units:
        print('no %s lines' % unit)
        sys.exit(1)
    problems = []
    if not close(named + st['other'], total, 0.0, 0.0021):
        problems.append('stages + other %.3f != total %.3f' % (named + st['other'], total))
    if not close(named, total, 0.03, 0.005):
        problems.append('named stages %.3f vs total %.3f' % (named, total))
    if os.environ.get('VTIME_SAN') != '1' and not close(total, wall, 0.05, 0.02):
        problems.append('total %.3f vs wall %.3f' % (total, wall))
    for ut, parts in units:
        unamed = sum(v for k, v in parts.items() if k != 'other')
        if sorted(parts) != want:
            problems.append('%s line stages: %s' % (unit, sorted(parts)))
        elif not close(unamed, ut, 0.05, 0.005):
            problems.append('%s: stages %.3f vs %.3f' % (unit, unamed, ut))
    usum = sum(ut for ut, _ in units)
    if not (usum <= st[stage] + 0.0021 and close(usum, st[stage], 0.03, 0.005)):
        problems.append('%s %.3f vs the %s stage %.3f' % (stage, usum, stage, st[stage]))
    print('run %d: wall %.3f s, total %.3f s, named stages %.3f s, %d %ss %.3f s of %.3f s%s' %
          (run + 1, wall, total, named, len(units), unit, usum, st[stage],
           ': ' + '; '.join(problems) if problems else ''))
    if not problems:
        sys.exit(0)
sys.exit(1)
EOF
}
vtime() { name=$1; shift; vtime_check bake "$T/$name" "$BAKE" -v "$@"; }
avtime() { shift; vtime_check apply "$B/elm-apply" -v "$@"; }

check "room, 2 lights at 512 (spot + cube): -v accounts for the wall time" vtime room --size 512 $ROOM
check "room, paper pipeline at 256: -v accounts for the wall time" vtime paper --pipeline paper --size 256 $ROOM
check "elm-apply, room and its 2 maps: -v accounts for the wall time" \
    avtime aroom --size 640x480 -o "$T/aroom.exr" $ROOM "$T/room/Spot.exr" "$T/room/Bulb.exr"
check "elm-apply, room, exact shading, pcf:1, PNG: -v accounts for the wall time" \
    avtime aexact --shade exact --filter pcf:1 --size 320x240 -o "$T/aexact.png" $ROOM "$T/room/Spot.exr" "$T/room/Bulb.exr"
check "elm-apply --pipeline paper, its 256 maps: -v accounts for the wall time" \
    avtime apaper --pipeline paper --size 320x240 -o "$T/apaper.exr" $ROOM "$T/paper/Spot.exr" "$T/paper/Bulb.exr"
if have_shared; then
    cat >"$T/sun.json" <<'EOJ'
{ "lights": [ { "name": "Sun", "type": "directional", "intensity": 3, "direction": [0.3, -1, -0.5] } ] }
EOJ
    check "Box at 256: -v accounts for the wall time" vtime box --lights "$T/sun.json" --size 256 "$SCENES/Box/glTF/Box.gltf"
    if "$BAKE" -q --gl egl --lights "$T/sun.json" --size 16 -o "$T/probe/" "$SCENES/Box/glTF/Box.gltf" 2>/dev/null; then
        check "Box at 256, EGL: -v accounts for the wall time" vtime boxegl --gl egl --lights "$T/sun.json" --size 256 \
            "$SCENES/Box/glTF/Box.gltf"
    else
        echo "SKIPPED: EGL has no context here: the EGL case did not run (tests/cli/egl.sh says why)" >&2
    fi
fi
summary vtime
