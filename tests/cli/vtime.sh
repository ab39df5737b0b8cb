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

# vtime NAME ARGS...: three runs of elm-bake -v ARGS -o DIR/; checks the sums
vtime() {
    name=$1; shift
    python3 - "$T/$name" "$BAKE" -v "$@" <<'EOF'
import os, re, shutil, subprocess, sys, time
out, cmd = sys.argv[1], sys.argv[2:]
S = r'([0-9]+\.[0-9]+) s'
def close(a, b, rel, ab):
    return abs(a - b) <= rel * max(a, b) + ab
best = None
for run in range(3):
    shutil.rmtree(out, ignore_errors=True)
    t0 = time.monotonic()
    p = subprocess.run(cmd + ['-o', out + '/'], stderr=subprocess.PIPE, text=True)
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
    need = ['start-up', 'load', 'context', 'upload', 'lights', 'commit', 'exit', 'other']
    if any(k not in st for k in need):
        print('time line lacks a stage: ' + tl[-1])
        sys.exit(1)
    named = sum(st[k] for k in need if k != 'other')
    lights = []
    for l in lines:
        lm = re.search(r': light "[^"]*" \([^)]*\): ' + S + ' = (.*?);', l)
        if lm:
            parts = dict((k, float(v)) for k, v in re.findall(r'([a-z]+) ' + S, lm.group(2)))
            lights.append((float(lm.group(1)), parts))
    if not lights:
        print('no light lines')
        sys.exit(1)
    problems = []
    if not close(named + st['other'], total, 0.0, 0.0021):
        problems.append('stages + other %.3f != total %.3f' % (named + st['other'], total))
    if not close(named, total, 0.03, 0.005):
        problems.append('named stages %.3f vs total %.3f' % (named, total))
    if os.environ.get('VTIME_SAN') != '1' and not close(total, wall, 0.05, 0.02):
        problems.append('total %.3f vs wall %.3f' % (total, wall))
    for lt, parts in lights:
        lnamed = sum(v for k, v in parts.items() if k != 'other')
        if sorted(parts) != sorted(['upload', 'setup', 'render', 'readback', 'encode', 'write', 'other']):
            problems.append('light line stages: %s' % sorted(parts))
        elif not close(lnamed, lt, 0.05, 0.005):
            problems.append('light: stages %.3f vs %.3f' % (lnamed, lt))
    lsum = sum(lt for lt, _ in lights)
    if not (lsum <= st['lights'] + 0.0021 and close(lsum, st['lights'], 0.03, 0.005)):
        problems.append('lights %.3f vs the lights stage %.3f' % (lsum, st['lights']))
    print('run %d: wall %.3f s, total %.3f s, named stages %.3f s, %d lights %.3f s of %.3f s%s' %
          (run + 1, wall, total, named, len(lights), lsum, st['lights'],
           ': ' + '; '.join(problems) if problems else ''))
    if not problems:
        sys.exit(0)
sys.exit(1)
EOF
}

# avtime NAME ARGS...: three runs of elm-apply -v ARGS; checks the sums
avtime() {
    name=$1; shift
    python3 - "$B/elm-apply" -v "$@" <<'EOF'
import os, re, subprocess, sys, time
cmd = sys.argv[1:]
S = r'([0-9]+\.[0-9]+) s'
def close(a, b, rel, ab):
    return abs(a - b) <= rel * max(a, b) + ab
for run in range(3):
    t0 = time.monotonic()
    p = subprocess.run(cmd, stderr=subprocess.PIPE, text=True)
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
    need = ['start-up', 'load', 'maps', 'setup', 'context', 'upload', 'cameras', 'commit', 'exit', 'other']
    if any(k not in st for k in need):
        print('time line lacks a stage: ' + tl[-1])
        sys.exit(1)
    named = sum(st[k] for k in need if k != 'other')
    cams = []
    for l in lines:
        cm = re.search(r': camera "[^"]*" \([^)]*\): ' + S + ' = (.*?);', l)
        if cm:
            body = re.sub(r' \([a-z]+\)', '', cm.group(2))
            parts = dict((k.strip(), float(v)) for k, v in re.findall(r'([a-z][a-z ]*) ' + S, body))
            cams.append((float(cm.group(1)), parts))
    if not cams:
        print('no camera lines')
        sys.exit(1)
    problems = []
    if not close(named + st['other'], total, 0.0, 0.0021):
        problems.append('stages + other %.3f != total %.3f' % (named + st['other'], total))
    if not close(named, total, 0.03, 0.005):
        problems.append('named stages %.3f vs total %.3f' % (named, total))
    if os.environ.get('VTIME_SAN') != '1' and not close(total, wall, 0.05, 0.02):
        problems.append('total %.3f vs wall %.3f' % (total, wall))
    want = sorted(['map setup', 'framebuffer', 'render', 'readback', 'shade', 'write', 'other'])
    for ct, parts in cams:
        cnamed = sum(v for k, v in parts.items() if k != 'other')
        if sorted(parts) != want:
            problems.append('camera line stages: %s' % sorted(parts))
        elif not close(cnamed, ct, 0.05, 0.005):
            problems.append('camera: stages %.3f vs %.3f' % (cnamed, ct))
    csum = sum(ct for ct, _ in cams)
    if not (csum <= st['cameras'] + 0.0021 and close(csum, st['cameras'], 0.03, 0.005)):
        problems.append('cameras %.3f vs the cameras stage %.3f' % (csum, st['cameras']))
    print('run %d: wall %.3f s, total %.3f s, named stages %.3f s, %d cameras %.3f s of %.3f s%s' %
          (run + 1, wall, total, named, len(cams), csum, st['cameras'],
           ': ' + '; '.join(problems) if problems else ''))
    if not problems:
        sys.exit(0)
sys.exit(1)
EOF
}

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
