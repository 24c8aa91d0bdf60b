/* fw_resources.h - the controller's resource files, compiled into flash
 * (fw_resources.c is generated per controller by build_firmware.py). */
#ifndef HIL_FW_RESOURCES_H
#define HIL_FW_RESOURCES_H

#include <stddef.h>

#define FW_ROM_DIR "/rom" /* what fmu_resource_dir() gives the model */

typedef struct {
    const char *name; /* flat, as in the FMU's resources/ folder */
    const unsigned char *data;
    size_t size;
} FwFile;

extern const FwFile fw_files[];
extern const size_t fw_file_count;

#endif
