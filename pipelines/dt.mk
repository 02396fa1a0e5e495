# Stage 3: distance transforms of the masks (the silhouette loss reads these),
# $(STUDIO)/dt/camXX/NNNNNN.exr. One hfc-dt batch run per camera, as for the masks.
DTS := $(VIEWS:%=$(STUDIO)/dt/%.exr)

.PHONY: dt
dt: $(DTS)

define hfc_dt_camera
$(FRAMES:%=$(STUDIO)/dt/$(1)/%.exr) &: $(FRAMES:%=$(STUDIO)/masks/$(1)/%.png) | $(BIN)/hfc-dt
	@mkdir -p $(STUDIO)/dt/$(1)
	$(BIN)/hfc-dt $(DT_OPTS) --threads $(THREADS) -O $(STUDIO)/dt/$(1) $(FRAMES:%=$(STUDIO)/masks/$(1)/%.png)
endef
$(foreach c,$(CAMERAS),$(eval $(call hfc_dt_camera,$(c))))
