# SUR IV stack: every entry point. `make demo` and `make test` do their own setup.
SHELL := /bin/bash
.DEFAULT_GOAL := help

PYTHON   ?= python3
VENV     := .venv
PY       := $(VENV)/bin/python
BUILD    := build
PORT     ?= /dev/ttyACM0

APT_PKGS := gcc-avr avr-libc binutils-avr simavr libsimavr-dev libelf-dev avrdude \
            python3-venv python3-dev build-essential pkg-config clang-14 libclang-rt-14-dev
# node and npm (camera tests: MicroPython's WebAssembly port): Debian's nodejs npm, installed
# when the commands are missing (a node from elsewhere, e.g. NodeSource's, ships its own npm,
# and Debian's npm package conflicts with it)
APT_NODE_PKGS := nodejs npm
SUDO     := $(shell [ "$$(id -u)" = 0 ] || echo sudo)

# ---------------------------------------------------------------- setup
SETUP_STAMP := $(VENV)/.setup-stamp
MPY_WASM_VERSION := 1.26.0
NPM_STAMP := $(BUILD)/npm/.stamp-$(MPY_WASM_VERSION)

.PHONY: setup
setup: $(SETUP_STAMP) $(NPM_STAMP)

# Real MicroPython for the camera tests: the WebAssembly port under node (pinned).
$(NPM_STAMP): $(BUILD)/.apt-stamp
	@mkdir -p $(BUILD)/npm
	npm install --prefix $(BUILD)/npm --no-audit --no-fund --silent \
	  @micropython/micropython-webassembly-pyscript@$(MPY_WASM_VERSION)
	@touch $@

$(BUILD)/.apt-stamp: Makefile
	@mkdir -p $(BUILD)
	@missing=""; for p in $(APT_PKGS); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then \
	  for p in $(APT_NODE_PKGS); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	fi; \
	if [ -n "$$missing" ]; then \
	  echo "setup: installing Debian packages:$$missing"; \
	  $(SUDO) apt-get update -qq && DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -qq $$missing; \
	fi
	@touch $@

$(SETUP_STAMP): $(BUILD)/.apt-stamp requirements.txt pyproject.toml
	@[ -x $(PY) ] || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --disable-pip-version-check -r requirements.txt
	$(PY) -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation -e .
	@touch $@

# ---------------------------------------------------------------- generated MAVLink
GEN      := $(BUILD)/gen
DIALECT  := firmware/protocol/sur.xml
MAVGEN_C := $(GEN)/c/sur/mavlink.h
MAVGEN_PY:= $(GEN)/python/sur_mavlink.py

$(MAVGEN_C) $(MAVGEN_PY) &: $(DIALECT) $(SETUP_STAMP) tools/gen_mavlink.py
	$(PY) tools/gen_mavlink.py --xml $(DIALECT) --out $(GEN)

.PHONY: mavlink
mavlink: $(MAVGEN_C) $(MAVGEN_PY)

# ---------------------------------------------------------------- generated mixer table
# The thrust mixer's B and pseudo-inverse, from the frame geometry in tools/gen_mix.py.
# Its own directory: gen_mavlink.py replaces $(GEN)/c whole.
MIXGEN_H := $(GEN)/fw/mix_table.h

$(MIXGEN_H): tools/gen_mix.py $(SETUP_STAMP)
	$(PY) tools/gen_mix.py --out $@

.PHONY: mixtable
mixtable: $(MIXGEN_H)

# ---------------------------------------------------------------- firmware (avr-gcc)
FW       := firmware/atmega2560
AVR_DIR  := $(BUILD)/avr
AVR_ELF  := $(AVR_DIR)/sur.elf
CORE_SRC := $(wildcard $(FW)/core/*.c)
AVR_SRC  := $(wildcard $(FW)/port/avr/*.c)
FW_HDR   := $(wildcard $(FW)/core/*.h $(FW)/port/avr/*.h $(FW)/*.h)
AVR_CFLAGS := -mmcu=atmega2560 -DF_CPU=16000000UL -std=gnu99 -Os -g \
              -Wall -Wextra -Werror -Wshadow -Wdouble-promotion -Wstrict-prototypes \
              -ffunction-sections -fdata-sections -fshort-enums -mcall-prologues -mrelax -mstrict-X -fno-move-loop-invariants \
              -I$(FW) -I$(FW)/core -I$(FW)/port/avr -I$(GEN)/fw -isystem $(GEN)/c -isystem $(GEN)/c/sur \
              -idirafter /usr/include/simavr
AVR_LDFLAGS := -mmcu=atmega2560 -mrelax -Wl,--gc-sections -Wl,-Map=$(AVR_DIR)/sur.map \
               -Wl,--section-start=.mmcu=0x910000 -Wl,--undefined=_mmcu

$(AVR_ELF): $(CORE_SRC) $(AVR_SRC) $(FW_HDR) $(MAVGEN_C) $(MIXGEN_H) tools/fw_size.py
	@mkdir -p $(AVR_DIR)
	avr-gcc $(AVR_CFLAGS) $(CORE_SRC) $(AVR_SRC) $(AVR_LDFLAGS) -o $@ -lm
	avr-objcopy -O ihex -R .eeprom -R .mmcu $@ $(AVR_DIR)/sur.hex
	$(PY) tools/fw_size.py $@ --flash-max 65536 --ram-max 4096

.PHONY: firmware
firmware: $(AVR_ELF)

# ---------------------------------------------------------------- native build (cffi)
.PHONY: native native-asan
native: $(SETUP_STAMP) $(MAVGEN_C) $(MIXGEN_H)
	$(PY) -m hil.backends.native_build --variant plain
native-asan: $(SETUP_STAMP) $(MAVGEN_C) $(MIXGEN_H)
	$(PY) -m hil.backends.native_build --variant asan

# ---------------------------------------------------------------- planner hot loops (cffi)
.PHONY: planner
planner: $(SETUP_STAMP)
	$(PY) -m sur.plan.build_ext

# ---------------------------------------------------------------- simavr runner (cffi)
.PHONY: avrsim
avrsim: $(SETUP_STAMP)
	$(PY) -m hil.backends.avr_build

# ---------------------------------------------------------------- tests, demo, bench
ASAN_LIB = $(shell gcc -print-file-name=libasan.so)
UBSAN_LIB = $(shell gcc -print-file-name=libubsan.so)

.PHONY: test
# Both passes run even when the first has failures (so a known failure does not hide what
# the sanitizers say); the target fails if either did.
test: setup firmware native native-asan avrsim planner
	@status=0; $(PY) -m pytest -q || status=$$?; \
	echo "== native core under AddressSanitizer + UndefinedBehaviorSanitizer"; \
	LD_PRELOAD="$(ASAN_LIB) $(UBSAN_LIB)" ASAN_OPTIONS=detect_leaks=0 \
	  UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 SUR_NATIVE_VARIANT=asan \
	  $(PY) -m pytest -q -m native tests || status=$$?; \
	exit $$status

.PHONY: demo
demo: setup firmware avrsim planner
	$(PY) -m hil.demo --out $(BUILD)/demo

# one pool run: make sim [SCENARIO=hil/scenarios/tour6_4_3.toml] [BACKEND=native|avr]
SCENARIO ?= hil/scenarios/tour6_4_3.toml
BACKEND  ?= native
.PHONY: sim
sim: setup firmware native avrsim planner
	$(VENV)/bin/sur-sim run $(SCENARIO) --backend $(BACKEND) --out $(BUILD)/sim

# a Monte-Carlo campaign: make campaign [CAMPAIGN=hil/scenarios/campaigns/head_on.campaign.toml] [WORKERS=2]
CAMPAIGN ?= hil/scenarios/campaigns/head_on.campaign.toml
WORKERS  ?= 2
.PHONY: campaign
campaign: setup native
	$(VENV)/bin/sur-sim campaign $(CAMPAIGN) --out $(BUILD)/campaign/$(basename $(basename $(notdir $(CAMPAIGN)))) --workers $(WORKERS)

.PHONY: bench
bench: setup firmware native avrsim planner
	$(PY) -m bench.run --out $(BUILD)/bench

# Coverage-guided fuzzing of the native core (libFuzzer + ASan + UBSan, clang): each harness
# in tests/fuzz/ for FUZZ_S seconds (or until FUZZ_RUNS executions, FUZZ_S the cap), FUZZ_JOBS
# at once; report in build/fuzz/report.txt. The 10^7 run: make fuzz FUZZ_RUNS=10000000 FUZZ_S=14400 FUZZ_JOBS=2
FUZZ_S ?= 60
FUZZ_RUNS ?= 0
FUZZ_JOBS ?= 1
.PHONY: fuzz
fuzz: setup mavlink mixtable native
	$(PY) -m hil.fuzz_campaign --seconds $(FUZZ_S) --runs $(FUZZ_RUNS) --parallel $(FUZZ_JOBS) --out $(BUILD)/fuzz

.PHONY: flash
flash: firmware
	avrdude -c wiring -p atmega2560 -P $(PORT) -b 115200 -D -U flash:w:$(AVR_DIR)/sur.hex:i

.PHONY: clean
clean:
	rm -rf $(BUILD)

.PHONY: help
help:
	@echo "make demo    plan, upload and swim the paper's pool mission in the simulator"
	@echo "make test    every test (sets itself up on a fresh Debian 12 machine)"
	@echo "make sim [SCENARIO=hil/scenarios/....toml] [BACKEND=native|avr]   one pool run into build/sim"
	@echo "make campaign [CAMPAIGN=hil/scenarios/campaigns/....campaign.toml] [WORKERS=2]   Monte-Carlo trials into build/campaign"
	@echo "make setup | firmware | native | planner | bench | fuzz FUZZ_S=60 | flash PORT=/dev/ttyACM0 | clean"
