# Stage 1: the synthetic studio. One hfc-synth run writes all of $(STUDIO) (calib/, images/,
# gt/). hfc-synth writes every file atomically but in no "last file" order (calib/ comes first),
# so the rule's target is a stamp that exists only after a run that exited 0; it holds the
# options of that run, and a run with other options starts again.
SYNTH_DONE := $(STUDIO)/.synth-done
VIEWS := $(foreach c,$(CAMERAS),$(foreach f,$(FRAMES),$(c)/$(f)))
IMAGES := $(VIEWS:%=$(STUDIO)/images/%.png)
GT_MASKS := $(VIEWS:%=$(STUDIO)/gt/masks/%.png)

.PHONY: synth
synth: $(SYNTH_DONE)

ifneq ($(shell cat $(SYNTH_DONE) 2>/dev/null),$(strip $(SYNTH_OPTS)))
$(SYNTH_DONE): hfc-synth-options-changed
endif
.PHONY: hfc-synth-options-changed
$(SYNTH_DONE): | $(BIN)/hfc-synth
	@rm -f $@
	$(BIN)/hfc-synth -o $(STUDIO) $(SYNTH_OPTS) --threads $(THREADS)
	@echo '$(strip $(SYNTH_OPTS))' >$@
