# The default configuration: a tiny synthetic studio rendered by hfc-synth (docs/synth.md), so
# no real studio is needed; the whole demo takes a few minutes on 2 cores. Every variable can
# be overridden on the make command line (make ... STUDIO=/tmp/x SYNTH_OPTS="--cameras 2").
STUDIO ?= $(HFC_ROOT)/demo-out
THREADS ?= 0

# hfc-synth options: 8 cameras (stereo needs neighbours within about 45 degrees) x 2 frames
# of 256x256 and one rest-pose scan frame, no
# calibration boards (the cameras come from hfc-synth: CALIB_SOURCE=synth).
SYNTH_OPTS ?= --preset tiny --cameras 8 --frames 2 --size 256x256 --seed 1 --scan-frames 1 --board-frames 0
include $(HFC_ROOT)/pipelines/synth-config.mk

# Stage options (each tool's --help lists its options).
KEY_OPTS ?=
DT_OPTS ?= --to contour
MVS_ENGINE ?= cpu
MVS_OPTS ?=
CHAMFER_POINTS ?= 4000
CHAMFER_OPTS ?=
TEMPLATE_VERTICES ?= 3000
TEMPLATE_OPTS ?=
RIG_SKELETON ?= body
RIG_OPTS ?=
LIGHTFIT_OPTS ?= --ssaa 3
# Tile of the contact sheet (one column per camera and frame), and its frames.
CONTACT_TILE ?= 128x128
CONTACT_FRAMES ?= $(FRAMES)
