#include "semihost.h"

#ifdef PIL_HOST

#include <stdio.h>
#include <stdlib.h>

void sh_write0(const char *s)
{
    fputs(s, stdout);
}

void sh_exit(int ok)
{
    fflush(stdout);
    exit(ok ? EXIT_SUCCESS : EXIT_FAILURE);
}

#else

#include <errno.h>

#define SYS_WRITE0 0x04u
#define SYS_EXIT 0x18u
#define ADP_STOPPED_APPLICATION_EXIT 0x20026u
#define ADP_STOPPED_RUNTIME_ERROR_UNKNOWN 0x20024u

static unsigned int sh_call(unsigned int op, const void *arg)
{
    register unsigned int r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

void sh_write0(const char *s)
{
    (void)sh_call(SYS_WRITE0, s);
}

void sh_exit(int ok)
{
    /* On AArch32, r1 holds the reason code itself, not a pointer to a block. */
    unsigned long reason = ok ? ADP_STOPPED_APPLICATION_EXIT : ADP_STOPPED_RUNTIME_ERROR_UNKNOWN;
    (void)sh_call(SYS_EXIT, (const void *)reason);
    for (;;) {
    }
}

/* newlib hooks: the controller uses no heap or I/O, but libm/libc may reference these. */
void *_sbrk(int incr);
void _exit(int status);

void *_sbrk(int incr)
{
    (void)incr;
    errno = ENOMEM;
    return (void *)-1;
}

void _exit(int status)
{
    sh_exit(status == 0);
    for (;;) {
    }
}

#endif
