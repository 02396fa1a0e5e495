# Stage 2: green-screen keying. One mask per frame; per-image pattern rule.
FRAME_NAMES := $(shell i=0; while [ $$i -lt $(N_FRAMES) ]; do printf 'frame_%04d ' $$i; i=$$((i+1)); done)
FRAMES := $(FRAME_NAMES:%=$(STUDIO)/greenscreen/%.png)
MASKS := $(FRAME_NAMES:%=$(STUDIO)/masks/%.png)

.PHONY: synth masks
synth: $(FRAMES)
masks: $(MASKS)

# One run renders every frame (grouped target: make runs the recipe once for all of them).
$(FRAMES) &: | $(BIN)/hfc-greenscreen
	$(BIN)/hfc-greenscreen -O $(STUDIO)/greenscreen --count $(N_FRAMES) --size $(FRAME_SIZE) --seed $(SEED) --threads $(THREADS)

# A pattern rule with two targets: one run of hfc-key makes both (make treats them as a group).
$(STUDIO)/masks/%.png $(STUDIO)/despill/%.png: $(STUDIO)/greenscreen/%.png | $(BIN)/hfc-key
	@mkdir -p $(@D) $(STUDIO)/despill
	$(BIN)/hfc-key $(KEY_OPTS) --threads $(THREADS) $< -o $@ --despill $(STUDIO)/despill/$*.png
