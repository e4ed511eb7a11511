/* outfile.h - an output file that never claims success falsely.
 *
 * A regular file (or a new one) is written as PATH.part and renamed onto
 * PATH only when complete and every write, the flush and the close
 * succeeded; a failed or interrupted run keeps what it wrote in PATH.part
 * (or removes it, as the caller asks) and PATH is never a partial file.
 * Anything else that exists (a device such as /dev/null or /dev/full, a
 * FIFO) is written directly and never replaced. "-" is stdout: its errors
 * (a full disk behind a redirection) are reported too. */
#ifndef OUTFILE_H
#define OUTFILE_H

#include <stdio.h>

typedef struct {
    FILE *f;
    char path[4096];
    char part[4200];
    int direct;   /* writing PATH itself (device, FIFO, stdout) */
    int is_stdout;
} outfile_t;

/* @retval 0  @retval -1 errno set (cannot create) */
int outfile_open(outfile_t *o, const char *path);

enum { OUTFILE_KEEP_PART = 0, OUTFILE_COMMIT = 1, OUTFILE_DISCARD = 2 };

/* Flush and close. OUTFILE_COMMIT renames into place if everything
 * succeeded; OUTFILE_KEEP_PART leaves the rows in PATH.part; OUTFILE_DISCARD
 * removes it. @retval 0 every write succeeded  @retval -1 a write failed (errno) */
int outfile_close(outfile_t *o, int how);

#endif /* OUTFILE_H */
