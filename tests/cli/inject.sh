# The fault-injection tier (tests/faults/run.sh) in its quick mode; `make
# faults` runs every fault point.
exec sh tests/faults/run.sh "$@"
