/* pil_host.c - host reference of the PIL: replay a vector through the same
 * law and core sources the target image runs, write the same records.
 * usage: pil_host VECTOR RESULT   (exit 0 ok, 2 usage, 3 I/O or bad vector) */
#include <stdio.h>
#include <stdlib.h>

#include "../../firmware/port/cortex-m/pil_run.h"

static FILE *g_in, *g_out;

static int rd(void *ctx, uint32_t *w, unsigned n)
{
    (void)ctx;
    return (int)fread(w, 4, n, g_in);
}

static int wr(void *ctx, const uint32_t *w, unsigned n)
{
    (void)ctx;
    return fwrite(w, 4, n, g_out) == n ? 0 : -1;
}

int main(int argc, char **argv)
{
    if (argc != 3) {
        fprintf(stderr, "usage: pil_host VECTOR RESULT\n");
        return 2;
    }
    g_in = fopen(argv[1], "rb");
    if (g_in == NULL) {
        perror(argv[1]);
        return 3;
    }
    g_out = fopen(argv[2], "wb");
    if (g_out == NULL) {
        perror(argv[2]);
        return 3;
    }
    pil_stats_t st;
    const int rc = pil_run(rd, wr, NULL, NULL, &st);
    if (fclose(g_out) != 0 || rc != 0) {
        fprintf(stderr, "pil_host: %s: %s\n", argv[1], pil_strerror(rc));
        remove(argv[2]);
        return 3;
    }
    fprintf(stderr, "pil_host: %lu steps, %lu resets\n", (unsigned long)st.steps,
            (unsigned long)st.resets);
    return 0;
}
