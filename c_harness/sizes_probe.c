/* sizes_probe.c - compiled, never linked: `nm -S` on its object gives sizeof of the structs. */
#include "cobot_ctrl.h"

const char COBOT_SYM(sizeof_ctrl)[sizeof(cobot_ctrl)] = {0};
const char COBOT_SYM(sizeof_params)[sizeof(cobot_params)] = {0};
const char COBOT_SYM(sizeof_work)[sizeof(cobot_work)] = {0};
