# Stage 7a: the person-specific template, template/template.ply, from the rest-pose scan frames'
# MVS clouds (Poisson, largest component, trimmed to the hull, QEM to TEMPLATE_VERTICES, albedo).
# Scan frames of a turntable (hfc-synth's scan) are turned back by TURNTABLE_DEG per frame.
TEMPLATE := $(S)/template/template.ply

.PHONY: template
template: $(TEMPLATE)

$(TEMPLATE): $(SCAN_MVS) $(SCAN_MASKS) $(SCAN_IMAGES) $(SCAN_CALIB_FILES) | $(BIN)/hfc-template
	@mkdir -p $(@D)
	$(RUN) $(BIN)/hfc-template --studio $(S)/scan --frames $(call frame_list,$(SCAN_FRAMES)) \
	  $(SCAN_MVS:%=--cloud %) --vertices $(TEMPLATE_VERTICES) \
	  $(if $(and $(TURNTABLE_DEG),$(word 2,$(SCAN_FRAMES))),--turntable $(TURNTABLE_DEG)) $(TEMPLATE_OPTS) --quiet --threads $(THREADS) -o $@
