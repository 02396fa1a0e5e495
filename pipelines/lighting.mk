# Stage 8: per-camera SH lighting, lighting.txt, fitted on the masks of LIGHTING_FRAMES with the
# posed meshes LIGHTING_MESHES (a synthetic studio's gt/meshes; a recorded studio needs posed
# meshes from tracking, so its configs leave the stage out) coloured by LIGHTING_ALBEDO.
LIGHTING := $(if $(LIGHTING_MESHES),$(S)/lighting.txt)
LIGHTING_FRAMES ?= $(FRAMES)
LIGHTING_MESH_FILES := $(foreach f,$(LIGHTING_FRAMES),$(S)/$(subst %06d,$(f),$(LIGHTING_MESHES)))

.PHONY: lighting
lighting: $(LIGHTING)

$(S)/lighting.txt: $(foreach c,$(CAMERAS),$(foreach f,$(LIGHTING_FRAMES),$(S)/masks/$(c)/$(f).png $(S)/images/$(c)/$(f).png)) \
                   $(LIGHTING_MESH_FILES) $(CALIB_FILES) $(SYNTH_DONE) | $(BIN)/hfc-lightfit
	$(RUN) $(BIN)/hfc-lightfit --studio $(S) --masks masks --meshes $(LIGHTING_MESHES) \
	  $(if $(LIGHTING_ALBEDO),--albedo $(LIGHTING_ALBEDO)) --frames $(call frame_list,$(LIGHTING_FRAMES)) \
	  $(LIGHTFIT_OPTS) --quiet --threads $(THREADS) -o $@
