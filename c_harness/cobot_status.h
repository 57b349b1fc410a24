/* cobot_status.h - the status word returned by every call of the C harness.
 *
 * A status is a set of bits; 0 is "ok". Bits in COBOT_FAULTS are faults: a faulted step returns
 * the last safe command (and sets COBOT_HELD); the other bits only inform.
 */
#ifndef COBOT_STATUS_H
#define COBOT_STATUS_H

typedef unsigned int cobot_status;

#define COBOT_OK 0u
/* info: the Jacobian is near-singular and the damped least-squares step of eq. (12) was used
 * (the same bit as status 1 of <robot>_ik_step) */
#define COBOT_DAMPED 0x001u
/* fault: RPY singularity, |cos(pitch)| < cos_theta_min with the paper's RPY error (eq. 9) */
#define COBOT_RPY_SINGULAR 0x002u
/* fault: an input is NaN or +-Inf (measured q or qd, parameters at init) */
#define COBOT_BAD_INPUT 0x004u
/* fault: a measured joint or the next desired joint q_d is outside [q_min, q_max] */
#define COBOT_JOINT_LIMIT 0x008u
/* init: a work array of the controller is smaller than the generated code needs */
#define COBOT_WORK_TOO_SMALL 0x010u
/* init: a parameter is out of range (dt <= 0, W_i <= 0, tf <= 0, A == B, ...) or the generated
 * code does not have the layout this harness was built for */
#define COBOT_BAD_PARAMS 0x020u
/* fault: a result (q_d, qd_d, qdd_d, u or an IK output) came out NaN or Inf, e.g. from huge inputs */
#define COBOT_NOT_FINITE 0x040u
/* the command returned by this step is the held last safe command */
#define COBOT_HELD 0x080u
/* info: the command was clipped to +-tau_max (only when saturation is switched on) */
#define COBOT_SATURATED 0x100u
/* fault: the controller was not (successfully) initialised */
#define COBOT_NOT_INITIALISED 0x200u

#define COBOT_FAULTS (COBOT_RPY_SINGULAR | COBOT_BAD_INPUT | COBOT_JOINT_LIMIT | COBOT_WORK_TOO_SMALL | \
                      COBOT_BAD_PARAMS | COBOT_NOT_FINITE | COBOT_NOT_INITIALISED)
/* every bit a status can have */
#define COBOT_ALL_BITS 0x3ffu

/* Name of one status bit ("ok" for 0, "unknown" for anything else). */
const char *cobot_status_name(cobot_status bit);

#endif /* COBOT_STATUS_H */
