# Stage 3: distance transforms of the masks (the silhouette loss reads these),
# dt/camXX/NNNNNN.exr, one hfc-dt run per mask.
DTS := $(VIEWS:%=$(S)/dt/%.exr)

.PHONY: dt
dt: $(DTS)

$(S)/dt/%.exr: $(S)/masks/%.png | $(BIN)/hfc-dt
	@mkdir -p $(@D)
	$(RUN) $(BIN)/hfc-dt $(DT_OPTS) --quiet --threads $(THREADS) -O $(@D) $<
