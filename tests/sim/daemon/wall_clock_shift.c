// SPDX-License-Identifier: MIT
// LD_PRELOAD test shim: steps the wall clock of the process it is loaded into — and only
// the wall clock (CLOCK_REALTIME, CLOCK_REALTIME_COARSE, gettimeofday, time) — by the number
// of seconds written in the file named by $CALIB_WALL_SHIFT_FILE (re-read every 20 ms of
// monotonic time; no file: no shift). CLOCK_MONOTONIC passes through untouched. It lets a
// sim test jump calibd's system clock by an hour without touching the machine's clock.
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/time.h>
#include <time.h>

typedef int (*clock_gettime_fn)(clockid_t, struct timespec*);

static clock_gettime_fn real_clock_gettime(void) {
  static _Atomic(clock_gettime_fn) fn;
  clock_gettime_fn f = atomic_load(&fn);
  if (f == NULL) {
    f = (clock_gettime_fn)dlsym(RTLD_NEXT, "clock_gettime");
    atomic_store(&fn, f);
  }
  return f;
}

static _Atomic long long shift_ns;
static _Atomic long long next_read_ns;

static long long current_shift_ns(void) {
  struct timespec m;
  if (real_clock_gettime()(CLOCK_MONOTONIC, &m) != 0) return atomic_load(&shift_ns);
  const long long now = (long long)m.tv_sec * 1000000000LL + m.tv_nsec;
  if (now >= atomic_load(&next_read_ns)) {
    atomic_store(&next_read_ns, now + 20000000LL);
    const char* path = getenv("CALIB_WALL_SHIFT_FILE");
    FILE* f = path != NULL ? fopen(path, "r") : NULL;
    if (f != NULL) {
      double s = 0.0;
      if (fscanf(f, "%lf", &s) == 1) atomic_store(&shift_ns, (long long)(s * 1e9));
      fclose(f);
    }
  }
  return atomic_load(&shift_ns);
}

int clock_gettime(clockid_t id, struct timespec* ts) {
  const int rc = real_clock_gettime()(id, ts);
  if (rc == 0 && (id == CLOCK_REALTIME || id == CLOCK_REALTIME_COARSE)) {
    long long ns = (long long)ts->tv_sec * 1000000000LL + ts->tv_nsec + current_shift_ns();
    ts->tv_sec = (time_t)(ns / 1000000000LL);
    ts->tv_nsec = (long)(ns % 1000000000LL);
  }
  return rc;
}

int gettimeofday(struct timeval* tv, void* tz) {
  (void)tz;
  struct timespec ts;
  const int rc = clock_gettime(CLOCK_REALTIME, &ts);
  if (rc == 0 && tv != NULL) {
    tv->tv_sec = ts.tv_sec;
    tv->tv_usec = ts.tv_nsec / 1000;
  }
  return rc;
}

time_t time(time_t* out) {
  struct timespec ts;
  if (clock_gettime(CLOCK_REALTIME, &ts) != 0) return (time_t)-1;
  if (out != NULL) *out = ts.tv_sec;
  return ts.tv_sec;
}
