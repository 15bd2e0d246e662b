/* Minimal ARM semihosting (bkpt 0xab) for QEMU; with -DPIL_HOST the same API maps to stdio. */
#ifndef FTCGEN_SEMIHOST_H
#define FTCGEN_SEMIHOST_H

/* Print a NUL-terminated string on the host console (SYS_WRITE0). */
void sh_write0(const char *s);

/* Stop the program (SYS_EXIT); qemu exits 0 when ok is nonzero, 1 otherwise. */
void sh_exit(int ok);

#endif
