/* The board support the pages' main loops call (prototypes only: a wrong call into the controller fails, not the HAL). */
#include "sea.h"
void fault_halt(void);
void timer_start_hz(int hz);
void wait_for_tick(void);
void TIM2_IRQHandler(void);
sea_real encoder_link_rad(void);
sea_real encoder_motor_rad(void);
void read_encoders_and_velocities(sea_real x[SEA_N]);
int encoder_fault_cleared(void);
void motor_torque(sea_real u);
