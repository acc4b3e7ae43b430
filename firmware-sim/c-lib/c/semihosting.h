#ifndef ACC_SEMIHOSTING_H
#define ACC_SEMIHOSTING_H
void sh_puts(const char *s);
void sh_exit(int ok);
#endif
