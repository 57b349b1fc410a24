/* arm_board.h - the few board services of the Cortex-M4F test image (startup.c). */
#ifndef ARM_BOARD_H
#define ARM_BOARD_H

/* leave QEMU with this exit status */
void board_exit(int status);
/* the 25 MHz CMSDK timer 0: start it, and its counts since the start (40 instructions each
 * under -icount shift=0) */
void board_timer_start(void);
unsigned int board_timer_elapsed(void);
/* the 25 MHz clock's ratio to instructions under -icount shift=0 (1 ns per instruction) */
#define BOARD_INSNS_PER_COUNT 40u

#endif
