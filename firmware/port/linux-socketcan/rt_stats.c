/* rt_stats.c - period jitter statistics. */
#ifndef _GNU_SOURCE
#define _GNU_SOURCE
#endif
#include "rt_stats.h"

#include <math.h>
#include <stdlib.h>
#include <time.h>

static float g_dev[RT_STATS_MAX]; /* |period - nominal| [us] */

uint64_t rt_now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000000ull + (uint64_t)ts.tv_nsec;
}

void rt_stats_init(rt_stats_t *r, double period_s)
{
    r->period_ns = period_s * 1e9;
    r->last_ns = 0;
    r->n = 0;
    r->missed = 0;
    r->wakes = 0;
}

void rt_stats_wake(rt_stats_t *r, uint64_t expirations)
{
    const uint64_t now = rt_now_ns();
    r->wakes++;
    if (expirations > 1u) {
        r->missed += expirations - 1u;
    }
    if (r->last_ns != 0u && r->n < RT_STATS_MAX) {
        const double per = (double)(now - r->last_ns) / (double)(expirations ? expirations : 1u);
        g_dev[r->n++] = (float)(fabs(per - r->period_ns) / 1e3);
    }
    r->last_ns = now;
}

static int cmpf(const void *a, const void *b)
{
    const float x = *(const float *)a, y = *(const float *)b;
    return (x > y) - (x < y);
}

static double pct(const rt_stats_t *r, double p)
{
    if (r->n == 0u) {
        return NAN;
    }
    uint32_t i = (uint32_t)(p * (double)(r->n - 1u) + 0.5);
    return (double)g_dev[i];
}

void rt_stats_report(rt_stats_t *r, FILE *f, const char *who)
{
    qsort(g_dev, r->n, sizeof g_dev[0], cmpf);
    fprintf(f, "%s: period jitter |T - %.1f ms| p50 %.1f us, p99 %.1f us, max %.1f us over %u periods; "
            "deadline misses %llu\n", who, r->period_ns / 1e6, pct(r, 0.5), pct(r, 0.99),
            pct(r, 1.0), r->n, (unsigned long long)r->missed);
}

void rt_stats_json(rt_stats_t *r, FILE *f)
{
    /* call after rt_stats_report (sorted) */
    fprintf(f, "\"jitter_p50_us\": %.3f, \"jitter_p99_us\": %.3f, \"jitter_max_us\": %.3f, "
            "\"deadline_misses\": %llu, \"periods\": %u", pct(r, 0.5), pct(r, 0.99), pct(r, 1.0),
            (unsigned long long)r->missed, r->n);
}
