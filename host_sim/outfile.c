/* outfile.c - output files written as PATH.part and renamed when complete. */
#include "outfile.h"

#include <errno.h>
#include <string.h>
#include <sys/stat.h>

int outfile_open(outfile_t *o, const char *path)
{
    memset(o, 0, sizeof *o);
    if (strcmp(path, "-") == 0) {
        o->f = stdout;
        o->direct = o->is_stdout = 1;
        return 0;
    }
    if ((size_t)snprintf(o->path, sizeof o->path, "%s", path) >= sizeof o->path) {
        errno = ENAMETOOLONG;
        return -1;
    }
    struct stat st;
    if (stat(path, &st) == 0 && !S_ISREG(st.st_mode)) {
        if (S_ISDIR(st.st_mode)) {
            errno = EISDIR;
            return -1;
        }
        o->direct = 1; /* a device or a FIFO: write it, never replace it */
        o->f = fopen(path, "w");
        return (o->f != NULL) ? 0 : -1;
    }
    (void)snprintf(o->part, sizeof o->part, "%s.part", path);
    o->f = fopen(o->part, "w");
    return (o->f != NULL) ? 0 : -1;
}

int outfile_close(outfile_t *o, int how)
{
    if (o->f == NULL) {
        return 0;
    }
    int bad = fflush(o->f) != 0 || ferror(o->f);
    int saved = bad ? errno : 0;
    if (!o->is_stdout) {
        if (fclose(o->f) != 0 && !bad) {
            bad = 1;
            saved = errno;
        }
    }
    o->f = NULL;
    if (o->direct) {
        errno = saved;
        return bad ? -1 : 0;
    }
    if (how == OUTFILE_COMMIT && !bad) {
        if (rename(o->part, o->path) == 0) {
            return 0;
        }
        bad = 1;
        saved = errno;
    }
    if (how == OUTFILE_DISCARD || (how == OUTFILE_COMMIT && bad)) {
        (void)remove(o->part);
    }
    errno = saved;
    return bad ? -1 : 0;
}
