# Stage 6: Chamfer supervision, chamfer/NNNNNN.ply per frame: the MVS cloud cropped to the
# masks' visual hull, cleaned, downsampled to CHAMFER_POINTS, with oriented normals.
CHAMFER := $(SEL_FRAMES:%=$(S)/chamfer/%.ply)

.PHONY: chamfer
chamfer: $(CHAMFER)

$(S)/chamfer/%.ply: $(S)/mvs/%.ply $(foreach c,$(CAMERAS),$(S)/masks/$(c)/%.png) $(CALIB_FILES) | $(BIN)/hfc-chamfer
	@mkdir -p $(@D)
	$(RUN) $(BIN)/hfc-chamfer $< --studio $(S) --frame $* --points $(CHAMFER_POINTS) $(CHAMFER_OPTS) --quiet --threads $(THREADS) -o $@
