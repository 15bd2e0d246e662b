/* The "timer interrupt" of the race tests (test_torn_free.py, test_clear_fault_race.py): a POSIX
 * interval timer raising SIGALRM every 20 us, whose handler runs the steps. Define
 * _POSIX_C_SOURCE 200809L before including it. */
#include <signal.h>
#include <string.h>
#include <sys/time.h>
#ifdef __linux__
#include <sys/prctl.h>
#endif

static void start_timer_interrupt(void (*handler)(int))
{
    struct sigaction sa;
    struct itimerval every;
#ifdef __linux__
    prctl(PR_SET_TIMERSLACK, 1ul); /* expire on time, not up to 50 us late */
#endif
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = handler;
    sa.sa_flags = SA_RESTART;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGALRM, &sa, NULL);
    every.it_interval.tv_sec = 0;
    every.it_interval.tv_usec = 20;
    every.it_value = every.it_interval;
    setitimer(ITIMER_REAL, &every, NULL);
}
