/* The force model's kernels that hydro.c exports for the compiled control loop
 * (auv_mj/control/_c). P and I are a hook's packed coefficients (layout.h); units and
 * frames as auv_mj/physics/forces.py and propeller.py (SI, world frame for vectors). */
#ifndef AUV_HYDRO_KERNELS_H
#define AUV_HYDRO_KERNELS_H

#include <mujoco/mujoco.h>

/* BSeriesScrew.thrust_torque: thrust T (N) and torque Q (N m) at n (rev/s), advance
 * speed va (m/s), density rho (kg/m^3), all four quadrants. */
void auv_k_thrust_torque(const double* P, const int* I, double n, double va, double rho,
                         double* T, double* Q);
/* forces.disk_axial_flow: the duct's axial flow (m/s) behind an actuator disk. */
double auv_k_disk_axial_flow(double thrust, double va, double rho, double area);
/* forces.duct_fin_torque: the stator fins' torque about the duct axis (N m). */
double auv_k_duct_fin_torque(const double* P, const int* I, double screw_torque,
                             double axial_flow, double spin);
/* forces.ring_wing_force: the duct's side force and drag (N, world) for its axis n
 * and its velocity through the water vel (world). */
void auv_k_ring_wing_force(const double* P, const double n[3], const double vel[3],
                           double out[3]);
/* Current.at(t, depth) (m/s, world). */
void auv_k_current(const double* P, const int* I, double t, double depth, double out[3]);

#endif
