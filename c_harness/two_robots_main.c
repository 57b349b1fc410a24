/* two_robots_main.c - two robots' controllers in one program (make two-robots).
 *
 * Built without COBOT_ROBOT: it includes no harness header and reaches each robot only through
 * the robot-prefixed functions of two_robots.c (compiled per robot, with its own COBOT_ROBOT).
 * It interleaves the two closed loops tick by tick and prints each robot's last row.
 *
 *   two_robots [--steps N]      (default 500)
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#if !defined(TWO_ROBOT_A) || !defined(TWO_ROBOT_B)
#error "define TWO_ROBOT_A and TWO_ROBOT_B (the two robots' names, e.g. -DTWO_ROBOT_A=cobot7 -DTWO_ROBOT_B=panda)"
#endif

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define A_(name) CAT(CAT(TWO_ROBOT_A, _), name)
#define B_(name) CAT(CAT(TWO_ROBOT_B, _), name)

int A_(two_robots_init)(void);
int A_(two_robots_tick)(int last);
void A_(two_robots_report)(long steps);
int B_(two_robots_init)(void);
int B_(two_robots_tick)(int last);
void B_(two_robots_report)(long steps);

int main(int argc, char **argv)
{
    long steps = 500, k;
    if (argc == 3 && strcmp(argv[1], "--steps") == 0) steps = strtol(argv[2], 0, 10);
    if (steps < 1) {
        fprintf(stderr, "usage: two_robots [--steps N]\n");
        return 2;
    }
    if (!A_(two_robots_init)() || !B_(two_robots_init)()) {
        fprintf(stderr, "two_robots: init failed\n");
        return 1;
    }
    for (k = 0; k <= steps; ++k) {
        if (!A_(two_robots_tick)(k == steps) || !B_(two_robots_tick)(k == steps)) {
            fprintf(stderr, "two_robots: a plant left the finite numbers at tick %ld\n", k);
            return 1;
        }
    }
    A_(two_robots_report)(steps);
    B_(two_robots_report)(steps);
    return 0;
}
