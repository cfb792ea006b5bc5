/* Two-slot NOR flash calibration store. To be implemented. */
#include "calib/proto/cal_record.h"
