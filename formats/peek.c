/* peek.c - elm_map_peek: what an existing ELM was baked from, read from
 * its header alone (no pixels decoded): the format, elm:inputDigest,
 * elm:software, the layers and elm:model. elm-bake uses it to leave an
 * up-to-date output alone, elm-apply to load the scene once.
 * EXR through the OpenEXR header reader (exr.c); PNG by walking the
 * chunks to the first IDAT: IHDR's bit depth and the tEXt chunks. */
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "meta.h"

#define PEEK_MAX_TEXT (64u << 10)   /* bytes of PNG chunks read before IDAT */

static uint32_t be32(const unsigned char *p)
{
    return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | (uint32_t)p[3];
}

static void copy_text(const unsigned char *t, size_t n, char *out, size_t out_size)
{
    size_t k = n < out_size - 1 ? n : out_size - 1;
    memcpy(out, t, k);
    out[k] = 0;
}

static elm_status png_peek(int fd, uint64_t size, elm_map_peek_info *info)
{
    size_t n = size < PEEK_MAX_TEXT ? (size_t)size : PEEK_MAX_TEXT;
    unsigned char *b = malloc(n ? n : 1);
    if (!b)
        return ELM_ERR_OUT_OF_MEMORY;
    elm_status st = ELM_ERR_PARSE;
    if (pread(fd, b, n, 0) != (ssize_t)n || n < 8 + 25 || memcmp(b + 12, "IHDR", 4) != 0)
        goto out;
    info->format = b[24] == 16 ? ELM_FORMAT_PNG16 : b[24] == 8 ? ELM_FORMAT_PNG8 : ELM_FORMAT_DEFAULT;
    for (size_t off = 8; off + 12 <= n;) {
        uint32_t len = be32(b + off);
        if (len > n - off - 12 || memcmp(b + off + 4, "IDAT", 4) == 0)
            break;
        if (memcmp(b + off + 4, "tEXt", 4) == 0) {
            const unsigned char *k = b + off + 8, *z = memchr(k, 0, len);
            if (z) {
                size_t kl = (size_t)(z - k), vl = len - kl - 1;
                if (kl == 15 && memcmp(k, "elm:inputDigest", 15) == 0)
                    copy_text(z + 1, vl, info->digest, sizeof info->digest);
                else if (kl == 12 && memcmp(k, "elm:software", 12) == 0)
                    copy_text(z + 1, vl, info->software, sizeof info->software);
                else if (kl == 9 && memcmp(k, "elm:model", 9) == 0) {
                    char model[48];
                    copy_text(z + 1, vl, model, sizeof model);
                    int m = elm_model_from_name(model);
                    info->model = m > 0 ? (elm_shading_model)m : ELM_MODEL_LAMBERT;
                }
            }
        }
        off += 12 + (size_t)len;
    }
    st = ELM_OK;
out:
    free(b);
    return st;
}

elm_status elm_map_peek(const char *path, elm_map_peek_info *info)
{
    memset(info, 0, sizeof *info);
    int fd = open(path, O_RDONLY | O_CLOEXEC | O_NONBLOCK);
    if (fd < 0)
        return ELM_ERR_IO;
    struct stat sb;
    unsigned char magic[8];
    elm_status st = ELM_ERR_PARSE;
    if (fstat(fd, &sb) == 0 && S_ISREG(sb.st_mode) && pread(fd, magic, 8, 0) == 8) {
        static const unsigned char png[8] = { 0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n' };
        if (memcmp(magic, "\x76\x2f\x31\x01", 4) == 0)
            st = elm_exr_peek(fd, (uint64_t)sb.st_size, info);
        else if (memcmp(magic, png, 8) == 0)
            st = png_peek(fd, (uint64_t)sb.st_size, info);
    }
    close(fd);
    return st;
}
