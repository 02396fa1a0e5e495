# Stage 3: distance transforms of the masks (the silhouette loss reads these).
DTS := $(FRAME_NAMES:%=$(STUDIO)/dt/%.exr)
.PHONY: dt
dt: $(DTS)
$(STUDIO)/dt/%.exr: $(STUDIO)/masks/%.png | $(BIN)/hfc-dt
	@mkdir -p $(@D)
	$(BIN)/hfc-dt $(DT_OPTS) --threads $(THREADS) $< -o $@
