/* Compiles the protocol header as a microcontroller would (C99, warnings as errors) and checks round trips.
 */
#include "kinect_perception_can.h"

static int check_all(void) {
  kp_can_frame f;
  int bad = 0;
  kp_can_pose p = {-1500, 2099, -31416, 65535}, p2;
  kp_can_det_pos d = {62, 3, KP_CAN_CLASS_ROBOT, -32768, 32767, 350}, d2;
  kp_can_status s = {KP_CAN_FLAG_ENABLED, KP_CAN_SENSOR_END, 60, 4095, 1, 2, 3, -128}, s2;
  kp_can_enemy_track t = {-3000, 2100, -2048, 2047, 255}, t2;
  kp_can_encode_pose(&p, KP_CAN_DEFAULT_BASE_ID, &f);
  bad |= kp_can_decode_pose(&f, KP_CAN_DEFAULT_BASE_ID, &p2) != KP_CAN_OK || p2.x_mm != p.x_mm ||
         p2.heading_e4rad != p.heading_e4rad || p2.mc_time_ms != p.mc_time_ms;
  kp_can_encode_det_pos(&d, 0x100u, &f);
  bad |= kp_can_decode_det_pos(&f, 0x100u, &d2) != KP_CAN_OK || d2.index != 62 || d2.sequence != 3 ||
         d2.x_mm != -32768 || d2.height_mm != 350;
  kp_can_encode_status(&s, KP_CAN_DEFAULT_BASE_ID, &f);
  bad |= kp_can_decode_status(&f, KP_CAN_DEFAULT_BASE_ID, &s2) != KP_CAN_OK || s2.rate_half_hz != 60 ||
         s2.latency_100us != 4095 || s2.pitch_quarter_deg != -128 || s2.sensor != KP_CAN_SENSOR_END;
  kp_can_encode_enemy_track(&t, KP_CAN_DEFAULT_BASE_ID, &f);
  bad |= kp_can_decode_enemy_track(&f, KP_CAN_DEFAULT_BASE_ID, &t2) != KP_CAN_OK || t2.x_mm != -3000 ||
         t2.vx_mm_s != -2048 || t2.vy_mm_s != 2047 || t2.track_id != 255;
  return bad;
}

#ifdef KP_CAN_HOSTED
int main(void) {
  return check_all();
}
#else
int kp_can_c99_check(void) {
  return check_all();
}
#endif
