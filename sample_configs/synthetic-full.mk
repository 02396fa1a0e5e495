# The full synthetic studio (hfc-synth --preset full: 12 cameras x 60 frames of 512x512, 3 scan
# frames, calibration boards): the configuration the accuracy figures of docs/ are measured on.
#   make -f Makefile.pipeline CONFIG=sample_configs/synthetic-full.mk -j2 dataset
STUDIO ?= $(HFC_ROOT)/synthetic-full
THREADS ?= 1
SYNTH_OPTS ?= --preset full --seed 1
include $(HFC_ROOT)/pipelines/synth-config.mk

KEY_OPTS ?=
DT_OPTS ?= --to contour
MVS_ENGINE ?= cpu
MVS_OPTS ?=
CHAMFER_POINTS ?= 8000
CHAMFER_OPTS ?=
TEMPLATE_VERTICES ?= 5000
TEMPLATE_OPTS ?=
RIG_SKELETON ?= body
RIG_OPTS ?=
LIGHTFIT_OPTS ?= --ssaa 3
LIGHTING_FRAMES ?= $(wordlist 1,10,$(FRAMES))
CONTACT_TILE ?= 96x96
CONTACT_FRAMES ?= 000000
