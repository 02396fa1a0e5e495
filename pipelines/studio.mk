# Stage 1: the synthetic studio (SYNTH_OPTS set), or a recorded one (SYNTH_OPTS empty: images/,
# and calib/ unless the calib stage makes it, are the studio's own files).
#
# One hfc-synth run writes all of $(S): calib/, images/, gt/, scan/, boards/. hfc-synth writes
# every file atomically but in no "last file" order, so the rule's target is a stamp that exists
# only after a run that exited 0; it holds the options of that run, and other options start
# again. Every rule reading the studio's files depends on the stamp (SYNTH_DONE), and the files
# themselves are order-only targets of it: a fresh run renders them, a touched image rebuilds
# only what depends on that image, and a new render rebuilds everything.
IMAGES := $(VIEWS:%=$(S)/images/%.png)
SCAN_IMAGES := $(SCAN_VIEWS:%=$(S)/scan/images/%.png)
CALIB_NAMES := cameras.txt images.txt points3D.txt
CALIB_FILES := $(CALIB_NAMES:%=$(S)/calib/%)
SCAN_CALIB_FILES := $(CALIB_NAMES:%=$(S)/scan/calib/%)

ifneq ($(strip $(SYNTH_OPTS)),)
SYNTH_DONE := $(S)/.synth-done
.PHONY: synth
synth: $(SYNTH_DONE)

ifneq ($(shell cat $(SYNTH_DONE) 2>/dev/null),$(strip $(SYNTH_OPTS)))
$(SYNTH_DONE): hfc-synth-options-changed
endif
.PHONY: hfc-synth-options-changed
$(SYNTH_DONE): | $(BIN)/hfc-synth
	@rm -f $@
	$(RUN) $(BIN)/hfc-synth -o $(S) $(SYNTH_OPTS) --threads $(THREADS)
	@echo '$(strip $(SYNTH_OPTS))' >$@

SYNTH_FILES := $(IMAGES) $(SCAN_IMAGES) $(SCAN_CALIB_FILES) $(VIEWS:%=$(S)/gt/masks/%.png) \
  $(VIEWS:%=$(S)/gt/keypoints/%_keypoints.json) $(SCAN_VIEWS:%=$(S)/scan/gt/keypoints/%_keypoints.json) \
  $(FRAMES:%=$(S)/gt/meshes/%.ply) $(S)/gt/albedo.png
ifeq ($(CALIB_SOURCE),synth)
SYNTH_FILES += $(CALIB_FILES)
endif
$(SYNTH_FILES): | $(SYNTH_DONE) ;
else
SYNTH_DONE :=
.PHONY: synth
synth:
	@echo "synth: STUDIO=$(STUDIO) is a recorded studio (SYNTH_OPTS is empty): nothing to render"
endif
