# The default configuration: a tiny procedural green-screen studio, no real studio needed.
# Every variable can be overridden on the make command line (make ... STUDIO=/tmp/x).
STUDIO ?= $(HFC_ROOT)/demo-out
N_FRAMES ?= 4
FRAME_SIZE ?= 512x512
SEED ?= 1
THREADS ?= 0
KEY_OPTS ?=
DT_OPTS ?= --to contour
