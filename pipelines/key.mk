# Stage 2: green-screen keying, $(STUDIO)/masks/camXX/NNNNNN.png from images/camXX/NNNNNN.png.
# One hfc-key batch run per camera (a tool start costs 0.1-0.5 s): a grouped target, so make
# runs the recipe once for all of the camera's masks, and cameras run in parallel under -j.
MASKS := $(VIEWS:%=$(STUDIO)/masks/%.png)

.PHONY: masks
masks: $(MASKS)

define hfc_key_camera
$(FRAMES:%=$(STUDIO)/masks/$(1)/%.png) &: $(SYNTH_DONE) | $(BIN)/hfc-key
	@mkdir -p $(STUDIO)/masks/$(1)
	$(BIN)/hfc-key $(KEY_OPTS) --threads $(THREADS) -O $(STUDIO)/masks/$(1) $(FRAMES:%=$(STUDIO)/images/$(1)/%.png)
endef
$(foreach c,$(CAMERAS),$(eval $(call hfc_key_camera,$(c))))
