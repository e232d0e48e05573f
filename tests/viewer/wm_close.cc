// Asks the window named NAME to close, the way a window manager does (WM_DELETE_WINDOW), so that
// the test can check that closing the window quits cleanly. usage: wm_close NAME
#include <X11/Xlib.h>
#include <X11/Xutil.h>

#include <cstdio>
#include <cstring>

namespace {

Window Find(Display* d, Window w, const char* name) {
  char* n = nullptr;
  if (XFetchName(d, w, &n) && n) {
    const bool match = std::strcmp(n, name) == 0;
    XFree(n);
    if (match) return w;
  }
  Window root, parent, *children = nullptr;
  unsigned int count = 0;
  if (!XQueryTree(d, w, &root, &parent, &children, &count)) return 0;
  Window found = 0;
  for (unsigned int i = 0; i < count && !found; ++i) found = Find(d, children[i], name);
  if (children) XFree(children);
  return found;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  Display* d = XOpenDisplay(nullptr);
  if (!d) {
    std::fprintf(stderr, "wm_close: no display\n");
    return 1;
  }
  const Window w = Find(d, DefaultRootWindow(d), argv[1]);
  if (!w) {
    std::fprintf(stderr, "wm_close: no window named %s\n", argv[1]);
    return 1;
  }
  XEvent e;
  std::memset(&e, 0, sizeof e);
  e.xclient.type = ClientMessage;
  e.xclient.window = w;
  e.xclient.message_type = XInternAtom(d, "WM_PROTOCOLS", True);
  e.xclient.format = 32;
  e.xclient.data.l[0] = static_cast<long>(XInternAtom(d, "WM_DELETE_WINDOW", False));
  e.xclient.data.l[1] = CurrentTime;
  XSendEvent(d, w, False, NoEventMask, &e);
  XFlush(d);
  XCloseDisplay(d);
  return 0;
}
