# For synthetic configs: CAMERAS, FRAMES and SCAN_FRAMES derived from SYNTH_OPTS (the last
# --cameras/-n, --frames/-F and --scan-frames given; else the preset's: tiny 4 x 10 with 1 scan
# frame, full 12 x 60 with 3). hfc-synth names them camXX from cam00 and NNNNNN from 000000.
hfc_synth_count = $(shell printf '%s\n' $(SYNTH_OPTS) | awk -v a='$(1)' -v b='$(2)' \
  -v d='$(3)' -v full='$(4)' 'p { v = $$0; p = 0 } $$0 == a || $$0 == b { p = 1 } \
  index($$0, a "=") == 1 { v = substr($$0, length(a) + 2) } \
  $$0 == "--preset" || $$0 == "-p" { q = 1; next } q { pre = $$0; q = 0 } \
  $$0 == "--preset=full" { pre = "full" } \
  END { if (v == "") v = (pre == "full") ? full : d; print v }')
hfc_seq = $(shell i=0; while [ $$i -lt $(2) ]; do printf '$(1) ' $$i; i=$$((i+1)); done)
N_CAMERAS := $(call hfc_synth_count,--cameras,-n,4,12)
N_FRAMES := $(call hfc_synth_count,--frames,-F,10,60)
N_SCAN_FRAMES := $(call hfc_synth_count,--scan-frames,--scan-frames,1,3)
CAMERAS := $(call hfc_seq,cam%02d,$(N_CAMERAS))
FRAMES := $(call hfc_seq,%06d,$(N_FRAMES))
SCAN_FRAMES := $(call hfc_seq,%06d,$(N_SCAN_FRAMES))
# hfc-synth's scan turns the actor by 360 / (cameras x scan frames) degrees per scan frame.
TURNTABLE_DEG := $(shell awk 'BEGIN { print 360 / ($(N_CAMERAS) * $(N_SCAN_FRAMES) + ($(N_SCAN_FRAMES) == 0)) }')
CALIB_SOURCE ?= synth
KEYPOINTS_FROM ?= gt/keypoints
LIGHTING_MESHES ?= gt/meshes/%06d.ply
LIGHTING_ALBEDO ?= gt/albedo.png
