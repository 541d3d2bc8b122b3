/* The C firmware's platform: console output and exit under QEMU. */
#ifndef FIRMWARE_H
#define FIRMWARE_H
void firmware_print(const char *s);
void firmware_exit(int ok) __attribute__((noreturn));
#endif
