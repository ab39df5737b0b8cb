# The sample pipeline: how an asset build uses elm. Each light is its own
# target, so make rebakes only the maps whose inputs changed, and -j bakes
# them in parallel; the final pass then composites the camera's view from
# the maps.
#
#   make -C samples            bake every light of room.gltf into out/,
#                              then render out/frame.png (open this one)
#   make -C samples clean

ELM_BAKE  ?= ../build/elm-bake
ELM_APPLY ?= ../build/elm-apply
SCENE     := room.gltf
INPUTS    := $(SCENE) room.bin checker.png
SIZE      ?= 1024
OUT       := out
MAPS      := $(OUT)/Spot.exr $(OUT)/Bulb.exr
# PNG exposure in stops: the spot's pool of light is about 2 cd/m^2.
EXPOSURE  ?= -1.5

all: $(OUT)/frame.png $(OUT)/frame.exr $(OUT)/Spot.png figure1 figure2

$(OUT)/%.exr: $(INPUTS) $(ELM_BAKE)
	@mkdir -p $(OUT)
	$(ELM_BAKE) --light $* --size $(SIZE) -o $@ $(SCENE)

# A 16-bit PNG of the spot's map to look at (A holds depth, not coverage).
$(OUT)/%.png: $(INPUTS) $(ELM_BAKE)
	@mkdir -p $(OUT)
	$(ELM_BAKE) --light $* --size $(SIZE) --format png16 -o $@ $(SCENE)

# The final pass: the scene's camera, lit by both maps (the paper's
# Figure 1: all light comes from the maps), as an sRGB PNG, with the
# shadow mask of each light in out/masks/ (255 lit, 0 shadowed).
$(OUT)/frame.png: $(INPUTS) $(MAPS) $(ELM_APPLY)
	$(ELM_APPLY) --exposure $(EXPOSURE) --masks $(OUT)/masks -o $@ $(SCENE) $(MAPS)

# The same in linear radiance (cd/m^2), for compositing.
$(OUT)/frame.exr: $(INPUTS) $(MAPS) $(ELM_APPLY)
	$(ELM_APPLY) -o $@ $(SCENE) $(MAPS)

# The paper's Figure 1: a scene lit by two ELMs (two spots:
# figure1-lights.json turns the Bulb into a spot), all lighting and
# texturing in the maps' light channels (--no-incident: RGB as baked, the
# final pass draws geometry only and adds the maps); the same with the
# paper's own pipeline (--pipeline paper: fixed-function, 8-bit). Passes:
# two generation passes, then a depth pass and one pass per map.
FIG1_LIGHTS := figure1-lights.json
figure1: $(OUT)/figure1.png $(OUT)/figure1-paper.png

$(OUT)/fig1/%.exr: $(INPUTS) $(FIG1_LIGHTS) $(ELM_BAKE)
	@mkdir -p $(OUT)/fig1
	$(ELM_BAKE) --lights $(FIG1_LIGHTS) --light $* --size $(SIZE) --no-incident -o $@ $(SCENE)

$(OUT)/fig1-paper/%.exr: $(INPUTS) $(FIG1_LIGHTS) $(ELM_BAKE)
	@mkdir -p $(OUT)/fig1-paper
	$(ELM_BAKE) --pipeline paper --lights $(FIG1_LIGHTS) --light $* --size $(SIZE) -o $@ $(SCENE)

$(OUT)/figure1.png: $(OUT)/fig1/Spot.exr $(OUT)/fig1/Bulb.exr $(ELM_APPLY)
	$(ELM_APPLY) --lights $(FIG1_LIGHTS) --no-incident --exposure $(EXPOSURE) -o $@ $(SCENE) \
	    $(OUT)/fig1/Spot.exr $(OUT)/fig1/Bulb.exr

$(OUT)/figure1-paper.png: $(OUT)/fig1-paper/Spot.exr $(OUT)/fig1-paper/Bulb.exr $(ELM_APPLY)
	$(ELM_APPLY) --pipeline paper --lights $(FIG1_LIGHTS) --exposure $(EXPOSURE) -o $@ $(SCENE) \
	    $(OUT)/fig1-paper/Spot.exr $(OUT)/fig1-paper/Bulb.exr

# The paper's Figure 2: environment mapping with one ELM. A room whose six
# walls are the six faces of the cube map (figure2.gltf, written by
# make-figure2.py: fig2-wall-*.png are the walls' base colour,
# fig2-env-*.png the same as 16-bit linear faces), a metal sphere in the
# middle, one spot light: the generation pass renders the shadow channel,
# the light channel and the sphere's (and walls') reflection of the cube
# map for the camera, from the light (elm-bake --environment); the final
# pass draws the geometry (base pass: ambient) and applies the map.
# Reflections show only where the light sees the surface, as in the paper.
FIG2_INPUTS := figure2.gltf figure2.bin $(foreach f,px nx py ny pz nz,fig2-wall-$(f).png fig2-env-$(f).png)
FIG2_SIZE   ?= 2048
figure2: $(OUT)/figure2.png

$(OUT)/fig2/Spot.exr: $(FIG2_INPUTS) $(ELM_BAKE)
	@mkdir -p $(OUT)/fig2
	$(ELM_BAKE) --camera Main --environment 'fig2-env-%s.png' --size $(FIG2_SIZE) -o $@ figure2.gltf

$(OUT)/figure2.png: $(OUT)/fig2/Spot.exr $(ELM_APPLY)
	$(ELM_APPLY) --base ambient:0.08,0.08,0.08 --size 960x540 -o $@ figure2.gltf $(OUT)/fig2/Spot.exr

$(ELM_BAKE):
	$(MAKE) -C .. all

# (order-only: one build of the tools, even under -j)
$(ELM_APPLY): | $(ELM_BAKE)
	$(MAKE) -C .. all

clean:
	rm -rf $(OUT)

.PHONY: all clean figure1 figure2
