/* Calibration record codec (see calib/proto/cal_record.h). To be implemented. */
#include "calib/proto/cal_record.h"
