/* plant_rig.h - what AVSAPlant's model = physical and the rig firmware
 * (c_src/hil/rig/) share over AVSAPlant's variables: the rig's parameters
 * from the FMU's, their checks, and the encoders' quantisation. */
#ifndef PLANT_RIG_H
#define PLANT_RIG_H

#include "avsa_rig.h"
#include "fmu_model.h"

AvsaRigParams plant_rig_params(const FmuVars *v);
FmuStatus plant_rig_check(FmuInstance *fi, const FmuVars *v);
/* The two motors' voltages in the common frame from the inputs: input_mode =
 * drivers: drive1, drive2 as they are; voltages: V1, V2 by the paper's rule
 * (avsa_rig_voltages); either saturated to +-V_limit first. */
void plant_rig_voltages(const FmuVars *v, double e[2]);

/* An incremental encoder of ppr counts per revolution: the angle of one count,
 * and the count at an angle (from its homing point at angle 0). The reading
 * is encoder_quantum(ppr) * count. */
double encoder_quantum(int32_t ppr);
double encoder_counts(int32_t ppr, double angle);

#endif
