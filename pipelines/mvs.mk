# Stage 5: multi-view reconstruction, mvs/NNNNNN.ply per frame (and scan/mvs/ for the scan),
# from every camera's image and mask of the frame (hfc-mvs, MVS_ENGINE cpu|hull|colmap).
# The scan's clouds make the template, which wants precision over completeness: by default they
# keep only depths another camera confirms (SCAN_MVS_OPTS).
SCAN_MVS_OPTS ?= --solo-ncc 2
MVS := $(SEL_FRAMES:%=$(S)/mvs/%.ply)
SCAN_MVS := $(SCAN_FRAMES:%=$(S)/scan/mvs/%.ply)

.PHONY: mvs
mvs: $(MVS)

$(S)/mvs/%.ply: $(foreach c,$(CAMERAS),$(S)/images/$(c)/%.png $(S)/masks/$(c)/%.png) \
                $(CALIB_FILES) $(SYNTH_DONE) | $(BIN)/hfc-mvs
	@mkdir -p $(@D)
	$(RUN) $(BIN)/hfc-mvs --studio $(S) --frame $* --engine $(MVS_ENGINE) $(MVS_OPTS) --quiet --threads $(THREADS) -o $@
$(S)/scan/mvs/%.ply: $(foreach c,$(CAMERAS),$(S)/scan/images/$(c)/%.png $(S)/scan/masks/$(c)/%.png) \
                     $(SCAN_CALIB_FILES) $(SYNTH_DONE) | $(BIN)/hfc-mvs
	@mkdir -p $(@D)
	$(RUN) $(BIN)/hfc-mvs --studio $(S)/scan --frame $* --engine $(MVS_ENGINE) $(MVS_OPTS) $(SCAN_MVS_OPTS) --quiet --threads $(THREADS) -o $@
