/* bench_tick.c - the cost of one full controller tick (path + IK + integration + control law).
 *
 *   bench [--ticks N] [--flags "compiler flags to print"] [--ik-method nullspace|qp|pinv]
 *
 * The controller tracks the line path of scenario_<robot>.c with the measurement equal to its own
 * desired state (perfect tracking: no plant in the loop, the tick is the controller alone).
 * Host: the median, minimum and 90th percentile of the wall time of one tick (CLOCK_MONOTONIC).
 * Cortex-M4F under QEMU (-icount shift=0: one instruction per virtual ns): instructions per tick
 * from the board's 25 MHz timer (resolution 40 instructions), checked against a calibration loop
 * of known length, and the stack the tick used (the region below the stack pointer is painted
 * before the call and scanned after it; libm included).
 */
#if !defined(__arm__)
#define _POSIX_C_SOURCE 199309L /* clock_gettime */
#endif
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cobot_ctrl.h"
#include "cobot_scenario.h"

#ifdef __arm__
#include "arm_board.h"
#else
#include <time.h>
#endif

#define NJ COBOT_N
#define MAX_TICKS 100000

static int cmp_ul(const void *a, const void *b)
{
    unsigned long x = *(const unsigned long *)a, y = *(const unsigned long *)b;
    return x < y ? -1 : (x > y ? 1 : 0);
}

#ifdef __arm__
#define PAINT_BYTES (32u * 1024u)
#define PAINT 0xC5A5C5A5u

/* the region [sp - PAINT_BYTES, sp - 64) is painted; returns the lowest painted address */
static unsigned int *paint_below_sp(void)
{
    unsigned int sp, *p, *lo;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    lo = (unsigned int *)(sp - PAINT_BYTES);
    for (p = lo; p < (unsigned int *)(sp - 64u); ++p) *p = PAINT;
    return lo;
}

static unsigned int stack_used(unsigned int *lo)
{
    unsigned int sp, *p = lo;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    while (*p == PAINT && p < (unsigned int *)sp) ++p;
    return sp - (unsigned int)p;
}

static unsigned long calibrate(void)
{
    unsigned int n = 1000000u;
    board_timer_start();
    __asm__ volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"(n) : : "cc");
    return (unsigned long)board_timer_elapsed() * BOARD_INSNS_PER_COUNT;
}
#else
static unsigned long now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (unsigned long)ts.tv_sec * 1000000000ul + (unsigned long)ts.tv_nsec;
}
#endif

int main(int argc, char **argv)
{
    static cobot_ctrl ctrl;
    static unsigned long cost[MAX_TICKS];
    cobot_params prm;
    casadi_real q0[NJ], q[NJ], qd[NJ], u[NJ];
    long ticks = 2000, k;
    const char *flags = "(not given)", *method = "nullspace";
    cobot_status st, all = 0;
    int i;
#ifdef __arm__
    unsigned int stack_max = 0;
#endif
    for (i = 1; i + 1 < argc; i += 2) {
        if (strcmp(argv[i], "--ticks") == 0) ticks = strtol(argv[i + 1], 0, 10);
        else if (strcmp(argv[i], "--flags") == 0) flags = argv[i + 1];
        else if (strcmp(argv[i], "--ik-method") == 0) method = argv[i + 1];
    }
    if (ticks < 1 || ticks > MAX_TICKS) ticks = MAX_TICKS;
    cobot_scenario_params(&prm);
    cobot_scenario_path("line", &prm.path, q0);
    prm.ik_method = strcmp(method, "qp") == 0 ? COBOT_IK_QP : (strcmp(method, "pinv") == 0 ? COBOT_IK_PINV : COBOT_IK_NULLSPACE);
    st = cobot_ctrl_init(&ctrl, &prm, q0);
    if (st != COBOT_OK) {
        fprintf(stderr, "bench: init failed 0x%lx\n", st);
        return 1;
    }
    for (i = 0; i < NJ; ++i) qd[i] = 0;
    for (k = 0; k < ticks; ++k) {
        memcpy(q, ctrl.q_d, sizeof q);
#ifdef __arm__
        {
            unsigned int *lo = paint_below_sp(), used;
            board_timer_start();
            st = cobot_ctrl_step(&ctrl, q, qd, u);
            cost[k] = (unsigned long)board_timer_elapsed() * BOARD_INSNS_PER_COUNT;
            used = stack_used(lo);
            if (used > stack_max) stack_max = used;
        }
#else
        {
            unsigned long t0 = now_ns();
            st = cobot_ctrl_step(&ctrl, q, qd, u);
            cost[k] = now_ns() - t0;
        }
#endif
        all |= st;
        memcpy(qd, ctrl.last.qd_d, sizeof qd);
    }
    qsort(cost, (size_t)ticks, sizeof cost[0], cmp_ul);
#ifdef __arm__
    printf("bench cortex-m4f (qemu -icount shift=0), casadi_real = %s, ik_method %s, flags: %s: %ld ticks, instructions per tick: median %lu, "
           "min %lu, max %lu; stack of one tick %u bytes; calibration loop 2000000 instructions measured %lu; "
           "status bits seen 0x%lx\n",
           sizeof(casadi_real) == sizeof(double) ? "double" : "float", method, flags, ticks, cost[ticks / 2], cost[0],
           cost[ticks - 1], stack_max, calibrate(), all);
#else
    printf("bench host, casadi_real = %s, ik_method %s, flags: %s: %ld ticks, ns per tick: median %lu, min %lu, p90 %lu; "
           "status bits seen 0x%lx\n",
           sizeof(casadi_real) == sizeof(double) ? "double" : "float", method, flags, ticks, cost[ticks / 2], cost[0],
           cost[(ticks * 9) / 10], all);
#endif
    return 0;
}
