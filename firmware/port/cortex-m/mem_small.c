/* mem_small.c - memcpy and memset for the M0 firmware image (cross.mk links
 * it there only): byte loops of a few dozen bytes in place of newlib-nano's
 * 308 B, for the image's 16 KiB flash budget. The image copies frames of
 * 16 B and clears its state once at start-up, so speed does not matter; the
 * PIL images keep newlib's. The loops must not be turned back into calls to
 * memcpy/memset by the optimiser (loop distribution): hence the attribute. */
#include <stddef.h>
#include <string.h> /* the declarations these definitions replace */

#define MEM_SMALL __attribute__((optimize("no-tree-loop-distribute-patterns"), used))

MEM_SMALL void *memcpy(void *dst, const void *src, size_t n)
{
    unsigned char *d = (unsigned char *)dst;
    const unsigned char *s = (const unsigned char *)src;
    for (size_t i = 0u; i < n; i++) {
        d[i] = s[i];
    }
    return dst;
}

MEM_SMALL void *memset(void *dst, int c, size_t n)
{
    unsigned char *d = (unsigned char *)dst;
    for (size_t i = 0u; i < n; i++) {
        d[i] = (unsigned char)c;
    }
    return dst;
}
