# c_harness/Makefile - the firmware-style C loop on the host, in float, on a Cortex-M4F in QEMU.
#
#   make -C c_harness host float arm qemu sizes sanitize     (each is a target; see docs/c_harness.md)
#
#   host      build/host/loop         double, -O2, strict C99
#   float     build/float/loop        casadi_real = float
#   arm       build/arm/loop.elf      Cortex-M4F bare metal (double; build/arm-float/loop.elf: float)
#   qemu      runs build/arm/loop.elf under qemu-system-arm -machine mps2-an386: the CSV on stdout
#   sizes     .text/.data/.bss and the worst-case stack of the control library for the Cortex-M4F
#   sanitize  ASan + UBSan build of the loop and the fuzzer, run on both paths, the QP on the circle with
#             the ranges x 0.57, 100000 fuzz cases and 100000 direct ik_step_qp calls
#   valgrind  memcheck run of the host loop (both paths)
#   fuzz      the fuzzer (build/asan/fuzz) run alone
#   bench     host tick timing (build/host/bench) and Cortex-M4F instruction counts (QEMU -icount)
#   fault-check  build/host/fault_check and build/float/fault_check: every fault reaction's command
#   two-robots   build/two/two_robots: the control libraries of TWO_ROBOTS (cobot7 panda), each
#             compiled with its own COBOT_ROBOT, linked into one program that runs both
#
# Variables: ROBOT (cobot7), LOOP_ARGS (arguments of the loop for run-host, run-float and qemu),
# SCENARIO (the scenario source, default scenario_$(ROBOT).c), BUILD (build), FUZZ_CASES, TWO_ROBOTS,
# IK_METHOD (nullspace, qp or pinv: the IK method of run-host, run-float, qemu and bench; the loop's
# --ik-method), IK_QP (1: the QP method compiled in, the default; 0: left out, -DCOBOT_IK_QP_ENABLED=0).

ROBOT ?= cobot7
ROBOT_UPPER := $(shell echo $(ROBOT) | tr a-z A-Z)
GEN ?= ../generated/$(ROBOT)
BUILD ?= build
SCENARIO ?= scenario_$(ROBOT).c
LOOP_ARGS ?= --path line
FUZZ_CASES ?= 100000
IK_METHOD ?= nullspace
IK_QP ?= 1
# the methods make bench measures
BENCH_METHODS ?= nullspace qp
PYTHON ?= python3

ARM_CC ?= arm-none-eabi-gcc
ARM_SIZE ?= arm-none-eabi-size
ARM_NM ?= arm-none-eabi-nm
QEMU ?= qemu-system-arm
QEMU_FLAGS := -machine mps2-an386 -cpu cortex-m4 -nographic -monitor none -serial none
VALGRIND ?= valgrind

STRICT := -std=c99 -Wall -Wextra -Wpedantic -Werror
COMMON0 := $(STRICT) -ffp-contract=off -MMD -MP -DCOBOT_ROBOT=$(ROBOT) -DCOBOT_ROBOT_UPPER=$(ROBOT_UPPER) -I. -I$(GEN)
COMMON := $(COMMON0) -DCOBOT_IK_QP_ENABLED=$(IK_QP)
HOST_OPT ?= -O2
# the float build: casadi_real = float and nothing else (the generated code and the harness write every
# constant as (casadi_real)... and call math.h through their own float/double wrappers); the two
# warnings, errors under -Werror, prove that no expression is computed in double
FLOAT := -Dcasadi_real=float -DCOBOT_FLOAT_OUTPUT -Wdouble-promotion -Wfloat-conversion
SAN := -O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined -fsanitize=float-cast-overflow -fno-sanitize-recover=all
ARM_CPU := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
ARM_OPT ?= -Os
ARM_FLAGS := -Iarm $(ARM_CPU) $(ARM_OPT) -fno-math-errno -ffunction-sections -fdata-sections -fstack-usage -fcallgraph-info=su
ARM_LINK := $(ARM_CPU) -nostartfiles -T arm/mps2_an386.ld -Wl,--gc-sections

LIB := cobot_path.c cobot_ctrl.c
GEN_CTRL_NOQP := $(addprefix $(ROBOT)_,ik_step.c ik_step_rate.c computed_torque.c gravity.c)
GEN_CTRL := $(GEN_CTRL_NOQP) $(if $(filter 1,$(IK_QP)),$(ROBOT)_ik_step_qp.c)
GEN_SIM := $(addprefix $(ROBOT)_,plant_rk4.c fk.c)
LOOP := loop_main.c cobot_sim.c
CTRL_OBJ = $(addprefix $(BUILD)/$(1)/,$(LIB:.c=.o) $(GEN_CTRL:.c=.o))
NOQP_OBJ = $(addprefix $(BUILD)/$(1)/,$(LIB:.c=.o) $(GEN_CTRL_NOQP:.c=.o))
LOOP_OBJ = $(call CTRL_OBJ,$(1)) $(addprefix $(BUILD)/$(1)/,$(LOOP:.c=.o) $(GEN_SIM:.c=.o) scenario.o)

.DELETE_ON_ERROR:
.SECONDARY:
.PHONY: all host float arm qemu sizes sanitize valgrind fuzz bench run-host run-float fault-check two-robots clean
all: host float arm

# --- one object directory per variant: $(call variant,NAME,COMPILER,FLAGS) ---
define variant
$(BUILD)/$(1)/%.o: %.c | $(BUILD)/$(1)/
	$(2) $(3) -c $$< -o $$@
$(BUILD)/$(1)/%.o: $(GEN)/%.c | $(BUILD)/$(1)/
	$(2) $(3) -c $$< -o $$@
$(BUILD)/$(1)/%.o: arm/%.c | $(BUILD)/$(1)/
	$(2) $(3) -c $$< -o $$@
$(BUILD)/$(1)/scenario.o: $(SCENARIO) | $(BUILD)/$(1)/
	$(2) $(3) -c $$< -o $$@
-include $(wildcard $(BUILD)/$(1)/*.d)
endef
$(eval $(call variant,host,$(CC),$(COMMON) $(HOST_OPT)))
$(eval $(call variant,float,$(CC),$(COMMON) $(HOST_OPT) $(FLOAT)))
$(eval $(call variant,asan,$(CC),$(COMMON) $(SAN)))
$(eval $(call variant,arm,$(ARM_CC),$(COMMON) $(ARM_FLAGS)))
$(eval $(call variant,arm-float,$(ARM_CC),$(COMMON) $(ARM_FLAGS) $(FLOAT)))
# the library without the QP (make sizes: what the QP costs)
$(eval $(call variant,arm-noqp,$(ARM_CC),$(COMMON0) -DCOBOT_IK_QP_ENABLED=0 $(ARM_FLAGS)))
$(eval $(call variant,arm-float-noqp,$(ARM_CC),$(COMMON0) -DCOBOT_IK_QP_ENABLED=0 $(ARM_FLAGS) $(FLOAT)))

$(BUILD)/%/:
	mkdir -p $@

# --- host ---
host: $(BUILD)/host/loop
$(BUILD)/host/loop: $(call LOOP_OBJ,host)
	$(CC) $(HOST_OPT) -o $@ $^ -lm
$(BUILD)/host/bench: $(call CTRL_OBJ,host) $(BUILD)/host/bench_tick.o $(BUILD)/host/scenario.o
	$(CC) $(HOST_OPT) -o $@ $^ -lm
run-host: $(BUILD)/host/loop
	$(BUILD)/host/loop $(LOOP_ARGS) --ik-method $(IK_METHOD)

# --- float ---
float: $(BUILD)/float/loop
$(BUILD)/float/loop: $(call LOOP_OBJ,float)
	$(CC) $(HOST_OPT) -o $@ $^ -lm
run-float: $(BUILD)/float/loop
	$(BUILD)/float/loop $(LOOP_ARGS) --ik-method $(IK_METHOD)

# --- sanitizers, valgrind, fuzz ---
$(BUILD)/asan/loop: $(call LOOP_OBJ,asan)
	$(CC) $(SAN) -o $@ $^ -lm
$(BUILD)/asan/fuzz: $(call CTRL_OBJ,asan) $(BUILD)/asan/fuzz_step.o $(BUILD)/asan/scenario.o
	$(CC) $(SAN) -o $@ $^ -lm
sanitize: $(BUILD)/asan/loop $(BUILD)/asan/fuzz
	UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 ASAN_OPTIONS=detect_leaks=1:halt_on_error=1 \
	  $(BUILD)/asan/loop --path line --no-rows
	UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 ASAN_OPTIONS=detect_leaks=1:halt_on_error=1 \
	  $(BUILD)/asan/loop --path circle --no-rows
	UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 ASAN_OPTIONS=detect_leaks=1:halt_on_error=1 \
	  $(BUILD)/asan/loop --path circle --no-rows --ik-method qp --shrink-limits 0.57
	UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 ASAN_OPTIONS=detect_leaks=1:halt_on_error=1 \
	  $(BUILD)/asan/fuzz --cases $(FUZZ_CASES) --seed 1
fuzz: $(BUILD)/asan/fuzz
	$(BUILD)/asan/fuzz --cases $(FUZZ_CASES) --seed 1
$(BUILD)/host/fuzz: $(call CTRL_OBJ,host) $(BUILD)/host/fuzz_step.o $(BUILD)/host/scenario.o
	$(CC) $(HOST_OPT) -o $@ $^ -lm
valgrind: $(BUILD)/host/loop $(BUILD)/host/fuzz
	$(VALGRIND) --tool=memcheck --error-exitcode=99 --leak-check=full -q $(BUILD)/host/loop --path line --no-rows
	$(VALGRIND) --tool=memcheck --error-exitcode=99 --leak-check=full -q $(BUILD)/host/loop --path circle --no-rows
	$(VALGRIND) --tool=memcheck --error-exitcode=99 --leak-check=full -q $(BUILD)/host/fuzz --cases 5000 --qp-cases 5000 --seed 2

# --- Cortex-M4F ---
arm: $(BUILD)/arm/loop.elf $(BUILD)/arm-float/loop.elf
$(BUILD)/arm/loop.elf: $(call LOOP_OBJ,arm) $(BUILD)/arm/startup.o arm/mps2_an386.ld
	$(ARM_CC) $(ARM_LINK) -o $@ $(filter %.o,$^) -lc -lm -lgcc
$(BUILD)/arm-float/loop.elf: $(call LOOP_OBJ,arm-float) $(BUILD)/arm-float/startup.o arm/mps2_an386.ld
	$(ARM_CC) $(ARM_LINK) -o $@ $(filter %.o,$^) -lc -lm -lgcc
$(BUILD)/%/bench.elf: $(BUILD)/%/bench_tick.o $(BUILD)/%/startup.o $(BUILD)/%/scenario.o arm/mps2_an386.ld
	$(ARM_CC) $(ARM_LINK) -o $@ $(filter %.o,$^) -lc -lm -lgcc
$(BUILD)/arm/bench.elf: $(call CTRL_OBJ,arm)
$(BUILD)/arm-float/bench.elf: $(call CTRL_OBJ,arm-float)
# the control library alone, linked as a firmware would (the public functions as roots, unused
# sections dropped)
LIB_ROOTS := ctrl_init ctrl_step ctrl_step_target ctrl_step_setpoint ctrl_reset status_name
LIB_ROOT_FLAGS := $(foreach r,$(LIB_ROOTS),-Wl,-u,$(ROBOT)_$(r))
$(BUILD)/arm/ctrl_lib.o: $(call CTRL_OBJ,arm)
	$(ARM_CC) $(ARM_CPU) -nostdlib -r -Wl,--gc-sections $(LIB_ROOT_FLAGS) -o $@ $^
$(BUILD)/arm-float/ctrl_lib.o: $(call CTRL_OBJ,arm-float)
	$(ARM_CC) $(ARM_CPU) -nostdlib -r -Wl,--gc-sections $(LIB_ROOT_FLAGS) -o $@ $^
$(BUILD)/arm-noqp/ctrl_lib.o: $(call NOQP_OBJ,arm-noqp)
	$(ARM_CC) $(ARM_CPU) -nostdlib -r -Wl,--gc-sections $(LIB_ROOT_FLAGS) -o $@ $^
$(BUILD)/arm-float-noqp/ctrl_lib.o: $(call NOQP_OBJ,arm-float-noqp)
	$(ARM_CC) $(ARM_CPU) -nostdlib -r -Wl,--gc-sections $(LIB_ROOT_FLAGS) -o $@ $^

# the smallest firmware: library + libm + startup (make sizes)
$(BUILD)/%/firmware.elf: $(BUILD)/%/firmware_main.o $(BUILD)/%/startup.o $(BUILD)/%/scenario.o arm/mps2_an386.ld
	$(ARM_CC) $(ARM_LINK) -Wl,-Map=$(BUILD)/$*/firmware.map -o $@ $(filter %.o,$^) -lm -lc -lgcc
$(BUILD)/arm/firmware.elf: $(call CTRL_OBJ,arm)
$(BUILD)/arm-float/firmware.elf: $(call CTRL_OBJ,arm-float)
$(BUILD)/arm-noqp/firmware.elf: $(call NOQP_OBJ,arm-noqp)
$(BUILD)/arm-float-noqp/firmware.elf: $(call NOQP_OBJ,arm-float-noqp)

# --- every fault reaction's command (tests/test_c_harness.py runs both) ---
$(BUILD)/host/fault_check: $(call CTRL_OBJ,host) $(BUILD)/host/fault_check.o $(BUILD)/host/scenario.o
	$(CC) $(HOST_OPT) -o $@ $^ -lm
$(BUILD)/float/fault_check: $(call CTRL_OBJ,float) $(BUILD)/float/fault_check.o $(BUILD)/float/scenario.o
	$(CC) $(HOST_OPT) -o $@ $^ -lm
fault-check: $(BUILD)/host/fault_check $(BUILD)/float/fault_check
	$(BUILD)/host/fault_check
	$(BUILD)/float/fault_check

# --- two robots in one program: each robot's objects compiled with its own COBOT_ROBOT ---
TWO_ROBOTS ?= cobot7 panda
TWO_LIB := $(LIB) cobot_sim.c two_robots.c
define two_robot
$(BUILD)/two/$(1)/%.o: %.c | $(BUILD)/two/$(1)/
	$(CC) $(STRICT) -ffp-contract=off -MMD -MP -DCOBOT_ROBOT=$(1) -DCOBOT_ROBOT_UPPER=$(2) -I. -I../generated/$(1) $(HOST_OPT) -c $$< -o $$@
$(BUILD)/two/$(1)/%.o: ../generated/$(1)/%.c | $(BUILD)/two/$(1)/
	$(CC) $(STRICT) -ffp-contract=off -MMD -MP -DCOBOT_ROBOT=$(1) -DCOBOT_ROBOT_UPPER=$(2) -I. -I../generated/$(1) $(HOST_OPT) -c $$< -o $$@
-include $(wildcard $(BUILD)/two/$(1)/*.d)
TWO_OBJ += $(addprefix $(BUILD)/two/$(1)/,$(TWO_LIB:.c=.o) scenario_$(1).o \
	$(addprefix $(1)_,ik_step.o ik_step_rate.o ik_step_qp.o computed_torque.o gravity.o plant_rk4.o fk.o))
endef
$(foreach r,$(TWO_ROBOTS),$(eval $(call two_robot,$(r),$(shell echo $(r) | tr a-z A-Z))))
$(BUILD)/two/two_robots_main.o: two_robots_main.c | $(BUILD)/two/
	$(CC) $(STRICT) $(HOST_OPT) -DTWO_ROBOT_A=$(word 1,$(TWO_ROBOTS)) -DTWO_ROBOT_B=$(word 2,$(TWO_ROBOTS)) -c $< -o $@
$(BUILD)/two/two_robots: $(BUILD)/two/two_robots_main.o $(TWO_OBJ)
	$(CC) $(HOST_OPT) -o $@ $^ -lm
two-robots: $(BUILD)/two/two_robots
	$(BUILD)/two/two_robots

qemu: $(BUILD)/arm/loop.elf
	$(QEMU) $(QEMU_FLAGS) -semihosting-config \
	  enable=on,target=native$(subst $(space),,$(foreach a,loop $(LOOP_ARGS) --ik-method $(IK_METHOD),$(comma)arg=$(subst $(comma),$(comma)$(comma),$(a)))) \
	  -kernel $<

comma := ,
space := $(subst ,, )
ARM_BENCH_FLAGS = $(ARM_CC) $(ARM_CPU) $(ARM_OPT) -fno-math-errno -ffp-contract=off

SIZE_VARIANTS := arm-float arm arm-float-noqp arm-noqp
sizes: $(foreach v,$(SIZE_VARIANTS),$(BUILD)/$(v)/ctrl_lib.o $(BUILD)/$(v)/firmware.elf $(BUILD)/$(v)/sizes_probe.o)
	$(PYTHON) sizes.py --size $(ARM_SIZE) --nm $(ARM_NM) --build $(BUILD) --robot $(ROBOT) $(SIZE_VARIANTS)

bench: $(BUILD)/host/bench $(BUILD)/arm/bench.elf $(BUILD)/arm-float/bench.elf
	for m in $(BENCH_METHODS); do $(BUILD)/host/bench --ticks 2000 --ik-method $$m --flags "$(CC) $(HOST_OPT) -std=c99 -ffp-contract=off" || exit 1; done
	for m in $(BENCH_METHODS); do $(QEMU) $(QEMU_FLAGS) -icount shift=0 -semihosting-config \
	  enable=on,target=native,arg=bench,arg=--ticks,arg=20,arg=--ik-method,arg=$$m,arg=--flags,arg=$(subst $(space),+,$(ARM_BENCH_FLAGS)) \
	  -kernel $(BUILD)/arm/bench.elf || exit 1; done
	for m in $(BENCH_METHODS); do $(QEMU) $(QEMU_FLAGS) -icount shift=0 -semihosting-config \
	  enable=on,target=native,arg=bench,arg=--ticks,arg=20,arg=--ik-method,arg=$$m,arg=--flags,arg=$(subst $(space),+,$(ARM_BENCH_FLAGS)+float) \
	  -kernel $(BUILD)/arm-float/bench.elf || exit 1; done

clean:
	rm -rf $(BUILD)
