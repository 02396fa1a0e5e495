# The default configuration: a small synthetic studio rendered by hfc-synth (docs/synth.md), so
# no real studio is needed. Every variable can be overridden on the make command line
# (make ... STUDIO=/tmp/x SYNTH_OPTS="--cameras 2 --frames 3").
STUDIO ?= $(HFC_ROOT)/demo-out
THREADS ?= 0

# hfc-synth options (tiny preset, the tool's default). The demo renders only the performance:
# no rest-pose scan and no calibration boards, 4 cameras x 2 frames of 256x256, a few seconds.
SYNTH_OPTS ?= --preset tiny --cameras 4 --frames 2 --size 256x256 --seed 1 --scan-frames 0 --board-frames 0

# The cameras and frames the stages run over, derived from SYNTH_OPTS (the last --cameras/-n
# and --frames/-F given; else the preset's counts: tiny 4 x 10, full 12 x 60). hfc-synth names
# them camXX from cam00 and NNNNNN from 000000.
hfc_synth_count = $(shell printf '%s\n' $(SYNTH_OPTS) | awk -v a='$(1)' -v b='$(2)' \
  -v d='$(3)' -v full='$(4)' 'p { v = $$0; p = 0 } $$0 == a || $$0 == b { p = 1 } \
  index($$0, a "=") == 1 { v = substr($$0, length(a) + 2) } \
  $$0 == "--preset" || $$0 == "-p" { q = 1; next } q { pre = $$0; q = 0 } \
  $$0 == "--preset=full" { pre = "full" } \
  END { if (v == "") v = (pre == "full") ? full : d; print v }')
N_CAMERAS := $(call hfc_synth_count,--cameras,-n,4,12)
N_FRAMES := $(call hfc_synth_count,--frames,-F,10,60)
# cam00 cam01 ... and 000000 000001 ...
CAMERAS := $(shell i=0; while [ $$i -lt $(N_CAMERAS) ]; do printf 'cam%02d ' $$i; i=$$((i+1)); done)
FRAMES := $(shell i=0; while [ $$i -lt $(N_FRAMES) ]; do printf '%06d ' $$i; i=$$((i+1)); done)

# Stage options.
KEY_OPTS ?=
DT_OPTS ?= --to contour
# Tile of the contact sheet (one column per camera and frame).
CONTACT_TILE ?= 128x128
# Frames shown in the contact sheet (all by default; a few for a large studio).
CONTACT_FRAMES ?= $(FRAMES)
