/* A Kinect 1414 motor device (045e:02b0) on the guest's dummy_hcd through gadgetfs: answers the accelerometer
 * request (vendor 0xC0/0x32, 10 bytes) with fixed counts, acknowledges the LED request (0x40/0x06) and logs
 * it, and leaves accelerometer requests unanswered while the file HANG_FLAG exists (a motor that stops
 * answering). usage: kinect_motor_gadget X Y Z TILT HANG_FLAG (counts, 819 per g; tilt in 0.5 degree) */
#define _DEFAULT_SOURCE /* usleep */
#include <errno.h>
#include <fcntl.h>
#include <linux/usb/ch9.h>
#include <linux/usb/gadgetfs.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static int put_config(uint8_t* p) { /* one configuration, one vendor interface without endpoints */
  const uint8_t config[9] = {9, USB_DT_CONFIG, 18, 0, 1, 1, 0, USB_CONFIG_ATT_ONE | USB_CONFIG_ATT_SELFPOWER,
                             50};
  const uint8_t iface[9] = {9, USB_DT_INTERFACE, 0, 0, 0, 0xff, 0, 0, 0};
  memcpy(p, config, 9);
  memcpy(p + 9, iface, 9);
  return 18;
}

static int open_udc(void) { /* /dev/gadget/<the controller>, configured with our descriptors */
  const char* names[] = {"/dev/gadget/dummy_udc", "/dev/gadget/dummy_udc.0"};
  int fd = -1;
  for (unsigned i = 0; i < 2 && fd < 0; ++i) fd = open(names[i], O_RDWR);
  if (fd < 0) return -1;
  uint8_t buf[4 + 18 + 18 + 18] = {0}; /* tag 0, full-speed config, high-speed config, device */
  int n = 4;
  n += put_config(buf + n);
  n += put_config(buf + n);
  const uint8_t device[18] = {18,   USB_DT_DEVICE, 0x00, 0x02, 0,    0, 0, 64, 0x5e,
                              0x04, 0xb0,          0x02, 0x05, 0x01, 0, 0, 0,  1};
  memcpy(buf + n, device, 18);
  n += 18;
  if (write(fd, buf, (size_t)n) != n) {
    perror("kinect_motor_gadget: descriptors");
    close(fd);
    return -1;
  }
  return fd;
}

int main(int argc, char** argv) {
  if (argc != 6) {
    fprintf(stderr, "usage: kinect_motor_gadget X Y Z TILT HANG_FLAG\n");
    return 2;
  }
  const int16_t axes[3] = {(int16_t)atoi(argv[1]), (int16_t)atoi(argv[2]), (int16_t)atoi(argv[3])};
  const int8_t tilt = (int8_t)atoi(argv[4]);
  const char* hang_flag = argv[5];
  uint8_t reply[10] = {0};
  for (int i = 0; i < 3; ++i) {
    reply[2 + 2 * i] = (uint8_t)((uint16_t)axes[i] >> 8);
    reply[3 + 2 * i] = (uint8_t)((uint16_t)axes[i] & 0xff);
  }
  reply[8] = (uint8_t)tilt;
  const int fd = open_udc();
  if (fd < 0) return 1;
  setvbuf(stdout, NULL, _IOLBF, 0);
  printf("gadget up\n");
  unsigned answered = 0, unanswered = 0;
  for (;;) {
    struct usb_gadgetfs_event ev[5];
    const ssize_t n = read(fd, ev, sizeof ev);
    if (n < 0) {
      if (errno == EIDRM || errno == EL2HLT || errno == EINTR) continue; /* a request the host gave up on */
      perror("kinect_motor_gadget: read");
      return 1;
    }
    for (size_t i = 0; i < (size_t)n / sizeof ev[0]; ++i) {
      if (ev[i].type == GADGETFS_CONNECT) printf("connect speed %d\n", (int)ev[i].u.speed);
      if (ev[i].type != GADGETFS_SETUP) continue;
      const struct usb_ctrlrequest* s = &ev[i].u.setup;
      if (s->bRequestType == 0xC0 && s->bRequest == 0x32) {
        if (access(hang_flag, F_OK) == 0) {
          /* Unanswered: ep0 is not touched until the flag goes (a read now would stall the request), so each
           * request the host sends meanwhile times out. The reads after it report the aborts (EIDRM), stall
           * the last request, and return its stale event, whose answer dummy_hcd drops at the next setup. */
          ++unanswered;
          while (access(hang_flag, F_OK) == 0) usleep(10000);
        } else if (write(fd, reply, 10) == 10) {
          ++answered;
        }
        if ((answered + unanswered) % 30 == 1)
          printf("accel answered %u unanswered %u\n", answered, unanswered);
      } else if (s->bRequestType == 0x40 && s->bRequest == 0x06) {
        printf("led %u\n", (unsigned)s->wValue);
        if (read(fd, NULL, 0) < 0) perror("kinect_motor_gadget: led status");
      } else if ((s->bRequestType & USB_DIR_IN) == 0 && s->wLength == 0) {
        if (read(fd, NULL, 0) < 0) perror("kinect_motor_gadget: status"); /* SET_CONFIGURATION and the like */
      } else {
        printf("stall %02x.%02x\n", s->bRequestType, s->bRequest);
        if (read(fd, NULL, 0) < 0 && errno != EL2HLT) perror("kinect_motor_gadget: stall");
      }
    }
  }
}
