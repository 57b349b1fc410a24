/* startup.c - reset, semihosting and the newlib system calls for the Cortex-M4F image under
 * qemu-system-arm -machine mps2-an386 -semihosting-config enable=on,target=native,arg=...
 *
 * Reset copies .data, clears .bss, enables the FPU (CP10/CP11), reads the command line through
 * semihosting (SYS_GET_CMDLINE), calls main(argc, argv) and exits with its status
 * (SYS_EXIT_EXTENDED). stdout/stderr go to the host through SYS_WRITE on ":tt". This file belongs
 * to the test image, not to the control library (which calls no system function at all).
 */
#include <errno.h>
#include <stddef.h>
#include <string.h>
#include <sys/stat.h>

#include "arm_board.h"

extern unsigned int _sidata, _sdata, _edata, _sbss, _ebss, _heap_start, _heap_end;
int main(int argc, char **argv);
void Reset_Handler(void);
void Default_Handler(void);

#define SYS_OPEN 0x01
#define SYS_WRITE 0x05
#define SYS_GET_CMDLINE 0x15
#define SYS_EXIT_EXTENDED 0x20
#define ADP_STOPPED_APPLICATION_EXIT 0x20026

static int semihost(int op, void *arg)
{
    register int r0 __asm__("r0") = op;
    register void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

/* the vector table after the initial stack pointer (which the linker script writes at address 0):
 * reset, and every exception to Default_Handler */
__attribute__((section(".vectors"), used)) static void (*const vectors[15])(void) = {
    Reset_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
    0, 0, 0, 0, Default_Handler, Default_Handler, 0, Default_Handler, Default_Handler,
};

void board_exit(int status)
{
    int block[2];
    block[0] = ADP_STOPPED_APPLICATION_EXIT;
    block[1] = status;
    for (;;) {
        semihost(SYS_EXIT_EXTENDED, block);
    }
}

void Default_Handler(void)
{
    static const char msg[] = "fault: unexpected exception\n";
    int block[3];
    block[0] = 2; /* whatever handle: the message is best effort */
    block[1] = (int)msg;
    block[2] = (int)sizeof msg - 1;
    semihost(SYS_WRITE, block);
    board_exit(3);
}

static int tt_handle[3] = {-1, -1, -1};

static int open_tt(int fd)
{
    if (tt_handle[fd] < 0) {
        int block[3];
        block[0] = (int)":tt";
        block[1] = fd == 0 ? 0 : (fd == 1 ? 4 : 8); /* r: stdin, w: stdout, a: stderr */
        block[2] = 3;
        tt_handle[fd] = semihost(SYS_OPEN, block);
    }
    return tt_handle[fd];
}

#define MAX_ARGS 64
static char cmdline[2048];
static char *argv_buf[MAX_ARGS + 1];

void Reset_Handler(void)
{
    unsigned int *src = &_sidata, *dst = &_sdata;
    int argc = 0, block[2];
    char *p;
    while (dst < &_edata) *dst++ = *src++;
    for (dst = &_sbss; dst < &_ebss; ++dst) *dst = 0;
    /* CPACR: full access to CP10 and CP11 (the FPU) */
    *(volatile unsigned int *)0xE000ED88u |= 0xFu << 20;
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    block[0] = (int)cmdline;
    block[1] = (int)sizeof cmdline - 1;
    if (semihost(SYS_GET_CMDLINE, block) == 0) {
        cmdline[block[1]] = '\0';
        for (p = cmdline; *p && argc < MAX_ARGS;) {
            while (*p == ' ') *p++ = '\0';
            if (!*p) break;
            argv_buf[argc++] = p;
            while (*p && *p != ' ') ++p;
        }
    }
    if (argc == 0) {
        argv_buf[argc++] = (char *)"loop";
    }
    argv_buf[argc] = 0;
    board_exit(main(argc, argv_buf));
}

/* --- newlib system calls --- */
int _write(int fd, const char *buf, int len)
{
    int block[3], h;
    if (fd < 1 || fd > 2) {
        errno = EBADF;
        return -1;
    }
    h = open_tt(fd);
    block[0] = h;
    block[1] = (int)buf;
    block[2] = len;
    return len - semihost(SYS_WRITE, block);
}

int _read(int fd, char *buf, int len)
{
    (void)fd; (void)buf; (void)len;
    return 0;
}

void *_sbrk(ptrdiff_t incr)
{
    static char *brk = 0;
    char *prev;
    if (brk == 0) brk = (char *)&_heap_start;
    if (brk + incr > (char *)&_heap_end) {
        errno = ENOMEM;
        return (void *)-1;
    }
    prev = brk;
    brk += incr;
    return prev;
}

int _close(int fd) { (void)fd; return -1; }
int _fstat(int fd, struct stat *st) { (void)fd; memset(st, 0, sizeof *st); st->st_mode = S_IFCHR; return 0; }
int _isatty(int fd) { (void)fd; return 1; }
int _lseek(int fd, int off, int whence) { (void)fd; (void)off; (void)whence; return 0; }
int _kill(int pid, int sig) { (void)pid; (void)sig; errno = EINVAL; return -1; }
int _getpid(void) { return 1; }
void _exit(int status) { board_exit(status); }

/* --- the CMSDK APB timer 0 of the MPS2 (25 MHz): with -icount shift=0 one count is 40 instructions --- */
#define TIMER0_CTRL (*(volatile unsigned int *)0x40000000u)
#define TIMER0_VALUE (*(volatile unsigned int *)0x40000004u)
#define TIMER0_RELOAD (*(volatile unsigned int *)0x40000008u)

void board_timer_start(void)
{
    TIMER0_CTRL = 0;
    TIMER0_RELOAD = 0xFFFFFFFFu;
    TIMER0_VALUE = 0xFFFFFFFFu;
    TIMER0_CTRL = 1;
}

unsigned int board_timer_elapsed(void)
{
    return 0xFFFFFFFFu - TIMER0_VALUE;
}
