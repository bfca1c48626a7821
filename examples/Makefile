# The generated controller in a plain C control loop (README.md).
#   make run     export the scenario header, build bin/control_loop, run it (CSV in bin/)
#   make clean
PYTHON     ?= ../.venv/bin/python
CC         ?= cc
CFLAGS     ?= -O2 -std=c99 -Wall
SCENARIO   ?= paper
CONTROLLER ?= pid
N          ?= 4
# the generated files are named by the model id (a hash of the arm's kinematic structure)
MODEL      ?= $(shell $(PYTHON) -c "from nsctrl import build; print(build.planar_id($(N)))")

HEADER := bin/$(SCENARIO)_$(CONTROLLER).h
GEN    := ../generated/nsctrl_$(MODEL)

.PHONY: run clean

run: bin/control_loop
	./bin/control_loop > bin/control_loop.csv
	@echo "wrote bin/control_loop.csv"

# The scenario's numbers; rewritten when the scenario, the package or the manifest changes.
$(HEADER): $(wildcard ../nsctrl/*.py ../nsctrl/scenarios/*.toml ../nsctrl/robots/*.toml) $(GEN).json
	@mkdir -p bin
	$(PYTHON) -m nsctrl.export $(SCENARIO) --controller $(CONTROLLER) --out $@

bin/control_loop: control_loop.c ../nsctrl/csrc/nsctrl_timing.h $(HEADER) $(GEN).c $(GEN).h
	$(CC) $(CFLAGS) -I bin -I ../generated -I ../nsctrl/csrc -DNSCTRL_SCENARIO='"$(notdir $(HEADER))"' \
	  control_loop.c $(GEN).c -lm -o $@

clean:
	rm -rf bin
