/* Private: rotations as unit quaternions (x y z w), shared by the built-in
 * arm (src/rig.c), the character IK (src/character.c) and the character
 * bridge (src/gltf_character.cc). Not installed. */
#ifndef INTOMO_ROTATION_H
#define INTOMO_ROTATION_H

#ifdef __cplusplus
extern "C" {
#endif

/* The unit quaternion of the rotation matrix whose columns are the
 * orthonormal x, y, z (normalised against rounding). */
void intomo_quaternion_from_columns(const double x[3], const double y[3], const double z[3],
                                    double q[4]);

/* Scales q to unit length; a zero (or non-finite) q becomes the identity. */
void intomo_quaternion_normalise(double q[4]);

#ifdef __cplusplus
}
#endif

#endif
