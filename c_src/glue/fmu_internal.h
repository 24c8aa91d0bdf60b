/* fmu_internal.h - helpers shared by the glue's own files, not by models. */
#ifndef FMU_INTERNAL_H
#define FMU_INTERNAL_H

#include "fmu_core.h"

/* model_check + model_initialize at the current time. */
FmuStatus fmu_initialize_model(FmuInstance *fi);

/* Compute the outputs if they are stale; Error when one of them is not finite. */
FmuStatus fmu_ensure_outputs(FmuInstance *fi, const char *fn);

#endif
