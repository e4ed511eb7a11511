/* rt_stats.h - period jitter and deadline statistics of a periodic loop
 * (Linux SIL only). Periods are kept in a fixed array; percentiles at the end. */
#ifndef RT_STATS_H
#define RT_STATS_H

#include <stdint.h>
#include <stdio.h>

#define RT_STATS_MAX 400000u

typedef struct {
    double period_ns;          /* nominal */
    uint64_t last_ns;
    uint32_t n;                /* samples kept */
    uint64_t missed;           /* timer expirations beyond 1 per wake: deadline misses */
    uint64_t wakes;
} rt_stats_t;

uint64_t rt_now_ns(void);
void rt_stats_init(rt_stats_t *r, double period_s);
/* Record one wake-up; expirations is what the timerfd read returned. */
void rt_stats_wake(rt_stats_t *r, uint64_t expirations);
/* Print "jitter p50 .. p99 .. max .. us, deadline misses N" and fill JSON fields. */
void rt_stats_report(rt_stats_t *r, FILE *f, const char *who);
void rt_stats_json(rt_stats_t *r, FILE *f);

#endif /* RT_STATS_H */
