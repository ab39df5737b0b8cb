/* light.c - the glTF KHR_lights_punctual reference formulas and the
 * paper's shadow-channel encoding. The GLSL of bake.c mirrors these; the
 * unit tests hold both to them. */
#include <math.h>

#include "elm.h"

double elm_range_attenuation(double distance, double range)
{
    double d2 = distance * distance;
    if (!(d2 > 0.0))
        return 0.0;
    if (range <= 0.0)
        return 1.0 / d2;
    double r = distance / range;
    double w = 1.0 - r * r * r * r;
    w = w < 0.0 ? 0.0 : (w > 1.0 ? 1.0 : w);
    return w / d2;
}

double elm_spot_falloff(double cos_angle, double inner_cone, double outer_cone)
{
    double co = cos(outer_cone), ci = cos(inner_cone);
    double scale = 1.0 / fmax(0.001, ci - co);
    double offset = -co * scale;
    double a = cos_angle * scale + offset;
    a = a < 0.0 ? 0.0 : (a > 1.0 ? 1.0 : a);
    return a * a;
}

double elm_depth_encode(double z, double near_plane, double far_plane, double bias)
{
    return (far_plane - bias - z) / (far_plane - near_plane);
}
