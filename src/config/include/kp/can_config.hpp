// CAN output parameters (kept apart from the encoder so the config does not depend on the pipeline).
#pragma once

#include "kinect_perception_can.h"

namespace kp {

/// CAN output parameters.
struct CanConfig {
  int base_id = static_cast<int>(KP_CAN_DEFAULT_BASE_ID);  ///< 11-bit id of offset 0 (COMMAND)
  int max_detections = 20;  ///< detections sent per frame, nearest first (bus load: docs/can-protocol.md)
};

}  // namespace kp
