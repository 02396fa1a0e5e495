# Stage 2: green-screen keying, masks/camXX/NNNNNN.png from images/camXX/NNNNNN.png (and the
# same for the scan sequence). One hfc-key run per image: each mask depends on exactly its
# image, so a changed image rekeys one mask, and make -j spreads the images over the cores.
MASKS := $(VIEWS:%=$(S)/masks/%.png)
SCAN_MASKS := $(SCAN_VIEWS:%=$(S)/scan/masks/%.png)

.PHONY: masks
masks: $(MASKS) $(SEL_SCAN_VIEWS:%=$(S)/scan/masks/%.png)

$(S)/masks/%.png: $(S)/images/%.png $(SYNTH_DONE) | $(BIN)/hfc-key
	@mkdir -p $(@D)
	$(RUN) $(BIN)/hfc-key $(KEY_OPTS) --quiet --threads $(THREADS) -O $(@D) $<
$(S)/scan/masks/%.png: $(S)/scan/images/%.png $(SYNTH_DONE) | $(BIN)/hfc-key
	@mkdir -p $(@D)
	$(RUN) $(BIN)/hfc-key $(KEY_OPTS) --quiet --threads $(THREADS) -O $(@D) $<
