# The sample pipeline: how an asset build uses elm. Each light is its own
# target, so make rebakes only the maps whose inputs changed, and -j bakes
# them in parallel.
#
#   make -C samples            bake every light of room.gltf into out/
#   make -C samples clean

ELM_BAKE ?= ../build/elm-bake
SCENE    := room.gltf
INPUTS   := $(SCENE) room.bin checker.png
SIZE     ?= 1024
OUT      := out

all: $(OUT)/Spot.exr $(OUT)/Bulb.exr $(OUT)/Spot.png

$(OUT)/%.exr: $(INPUTS) $(ELM_BAKE)
	@mkdir -p $(OUT)
	$(ELM_BAKE) --light $* --size $(SIZE) -o $@ $(SCENE)

# A 16-bit PNG of the spot's map to look at (A holds depth, not coverage).
$(OUT)/%.png: $(INPUTS) $(ELM_BAKE)
	@mkdir -p $(OUT)
	$(ELM_BAKE) --light $* --size $(SIZE) --format png16 -o $@ $(SCENE)

$(ELM_BAKE):
	$(MAKE) -C .. all

clean:
	rm -rf $(OUT)

.PHONY: all clean
