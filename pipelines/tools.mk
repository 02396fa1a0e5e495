# The tools: built on demand into $(BIN). A tool binary is a prerequisite of the rules that run
# it, order-only, so that rebuilding a tool does not redo every output. One grouped rule: a
# single build makes them all, so make -j never runs two builds in one folder.
HFC_TOOLS := hfc-synth hfc-key hfc-dt hfc-kpconv hfc-montage hfc-lightfit hfc-calib \
  $(foreach t,hfc-mvs hfc-chamfer hfc-template hfc-rig,$(if $(wildcard $(HFC_ROOT)/tools/$(t).c),$(t)))
$(addprefix $(BIN)/,$(HFC_TOOLS)) &:
	$(HFC_ROOT)/scripts/build.sh >/dev/null
