# Sourced by tests/faults/run.sh and tests/cli/faults.sh after lib.inc:
# which fault injector (tests/faults/inject.cpp) reaches $BAKE and $APPLY.
#   INJ_MODE=wrap     the programs carry it, linked with --wrap (the ASan
#                     build of make asan: an LD_PRELOAD injector cannot run
#                     under AddressSanitizer); elm's own calls only
#   INJ_MODE=preload  $B/tests/libelm-inject.so through LD_PRELOAD=$PRELOAD
#   INJ_MODE=none     neither (INJ_WHY says why)
# Use as: ELM_FAULT=... LD_PRELOAD="$PRELOAD" "$BAKE" ...
INJ="$B/tests/libelm-inject.so"
[ -f "$INJ" ] || INJ="$ROOT/build/tests/libelm-inject.so"
PRELOAD=""
rm -f "$T/inject-probe"
ELM_FAULT_LOG="$T/inject-probe" "$BAKE" --version >/dev/null 2>&1
if [ -s "$T/inject-probe" ]; then
    INJ_MODE=wrap
elif ldd "$BAKE" 2>/dev/null | grep -q libasan; then
    INJ_MODE=none
    INJ_WHY="$BAKE is built with AddressSanitizer but without the --wrap injector (make asan links it in)"
elif [ -f "$INJ" ]; then
    INJ_MODE=preload
    PRELOAD=$INJ
else
    INJ_MODE=none
    INJ_WHY="no $INJ (make builds it)"
fi
rm -f "$T/inject-probe"
