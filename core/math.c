/* math.c - double-precision 4x4 matrices, column major (m[col*4 + row]). */
#include <math.h>
#include <string.h>

#include "elm.h"

void elm_mat4_identity(double out[16])
{
    memset(out, 0, 16 * sizeof out[0]);
    out[0] = out[5] = out[10] = out[15] = 1.0;
}

void elm_mat4_mul(const double a[16], const double b[16], double out[16])
{
    double r[16];
    for (int c = 0; c < 4; c++)
        for (int row = 0; row < 4; row++) {
            double s = 0.0;
            for (int k = 0; k < 4; k++)
                s += a[k * 4 + row] * b[c * 4 + k];
            r[c * 4 + row] = s;
        }
    memcpy(out, r, sizeof r);
}

int elm_mat4_invert(const double m[16], double out[16])
{
    /* Gauss-Jordan with partial pivoting on [m | I]. */
    double a[4][8];
    for (int r = 0; r < 4; r++)
        for (int c = 0; c < 4; c++) {
            a[r][c] = m[c * 4 + r];
            a[r][c + 4] = (r == c) ? 1.0 : 0.0;
        }
    for (int c = 0; c < 4; c++) {
        int piv = c;
        for (int r = c + 1; r < 4; r++)
            if (fabs(a[r][c]) > fabs(a[piv][c]))
                piv = r;
        if (!(fabs(a[piv][c]) > 1e-300))
            return 0;
        if (piv != c)
            for (int k = 0; k < 8; k++) {
                double t = a[c][k];
                a[c][k] = a[piv][k];
                a[piv][k] = t;
            }
        double inv = 1.0 / a[c][c];
        for (int k = 0; k < 8; k++)
            a[c][k] *= inv;
        for (int r = 0; r < 4; r++)
            if (r != c && a[r][c] != 0.0) {
                double f = a[r][c];
                for (int k = 0; k < 8; k++)
                    a[r][k] -= f * a[c][k];
            }
    }
    for (int r = 0; r < 4; r++)
        for (int c = 0; c < 4; c++)
            out[c * 4 + r] = a[r][c + 4];
    return 1;
}

void elm_mat4_transform_point(const double m[16], const double p[3], double out[3])
{
    double r[3];
    for (int i = 0; i < 3; i++)
        r[i] = m[i] * p[0] + m[4 + i] * p[1] + m[8 + i] * p[2] + m[12 + i];
    double w = m[3] * p[0] + m[7] * p[1] + m[11] * p[2] + m[15];
    if (w != 1.0 && w != 0.0)
        for (int i = 0; i < 3; i++)
            r[i] /= w;
    memcpy(out, r, sizeof r);
}

void elm_mat4_from_trs(const double t[3], const double q[4], const double s[3], double out[16])
{
    double x = q[0], y = q[1], z = q[2], w = q[3];
    double n = sqrt(x * x + y * y + z * z + w * w);
    if (n > 0.0) {
        x /= n; y /= n; z /= n; w /= n;
    } else {
        x = y = z = 0.0; w = 1.0;
    }
    double r[9] = {
        1 - 2 * (y * y + z * z), 2 * (x * y + z * w), 2 * (x * z - y * w),
        2 * (x * y - z * w), 1 - 2 * (x * x + z * z), 2 * (y * z + x * w),
        2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y),
    };
    for (int c = 0; c < 3; c++) {
        for (int row = 0; row < 3; row++)
            out[c * 4 + row] = r[c * 3 + row] * s[c];
        out[c * 4 + 3] = 0.0;
    }
    out[12] = t[0]; out[13] = t[1]; out[14] = t[2]; out[15] = 1.0;
}

void elm_mat4_look_dir(const double eye[3], const double dir[3], const double up[3], double out[16])
{
    /* Rows of the rotation: right, up', back (= -dir). */
    double f[3] = { dir[0], dir[1], dir[2] };
    double fl = sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
    for (int i = 0; i < 3; i++) f[i] /= fl;
    double s[3] = { f[1] * up[2] - f[2] * up[1], f[2] * up[0] - f[0] * up[2], f[0] * up[1] - f[1] * up[0] };
    double sl = sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]);
    for (int i = 0; i < 3; i++) s[i] /= sl;
    double u[3] = { s[1] * f[2] - s[2] * f[1], s[2] * f[0] - s[0] * f[2], s[0] * f[1] - s[1] * f[0] };
    elm_mat4_identity(out);
    for (int i = 0; i < 3; i++) {
        out[i * 4 + 0] = s[i];
        out[i * 4 + 1] = u[i];
        out[i * 4 + 2] = -f[i];
    }
    out[12] = -(s[0] * eye[0] + s[1] * eye[1] + s[2] * eye[2]);
    out[13] = -(u[0] * eye[0] + u[1] * eye[1] + u[2] * eye[2]);
    out[14] = (f[0] * eye[0] + f[1] * eye[1] + f[2] * eye[2]);
}

void elm_mat4_perspective(double fovy, double aspect, double znear, double zfar, double out[16])
{
    double f = 1.0 / tan(fovy / 2.0);
    memset(out, 0, 16 * sizeof out[0]);
    out[0] = f / aspect;
    out[5] = f;
    out[11] = -1.0;
    if (zfar > 0.0) {
        out[10] = (zfar + znear) / (znear - zfar);
        out[14] = 2.0 * zfar * znear / (znear - zfar);
    } else {
        out[10] = -1.0;
        out[14] = -2.0 * znear;
    }
}

void elm_mat4_ortho(double l, double r, double b, double t, double n, double f, double out[16])
{
    memset(out, 0, 16 * sizeof out[0]);
    out[0] = 2.0 / (r - l);
    out[5] = 2.0 / (t - b);
    out[10] = -2.0 / (f - n);
    out[12] = -(r + l) / (r - l);
    out[13] = -(t + b) / (t - b);
    out[14] = -(f + n) / (f - n);
    out[15] = 1.0;
}
