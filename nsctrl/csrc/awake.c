/* Keeping the torque loop's core awake (nsctrl/franka/loop.py, docs/franka.md "Timing").
 *
 * Between two robot states the loop thread waits about 0.97 ms in libfranka's UDP receive;
 * an idle core halts (a virtual CPU is descheduled by its host), and the next state finds
 * the caches and branch predictors cold: measured here, every step of a cycle then took
 * 4-6 times its back-to-back time. awake() pins the calling thread to the core it runs on
 * and starts a spinning thread on the same core at SCHED_IDLE, the lowest policy: it runs
 * only when nothing else wants the core, so the loop thread preempts it the moment its
 * state arrives, and the core never idles meanwhile. It costs that core's idle time while
 * the loop runs (what a kernel booted with idle=poll does to every core). stop() ends the
 * spinner and gives the calling thread its former CPU mask back.
 *
 * Part of the extension of module.c; allocation-free while it runs. */
#include "nsctrl_module.h" /* Python.h first: it defines _GNU_SOURCE (CPU_SET, sched_getcpu) */
#include <errno.h>
#include <pthread.h>
#include <sched.h>
#include <string.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define RELAX() _mm_pause()
#elif defined(__aarch64__)
#define RELAX() __asm__ __volatile__("yield" ::: "memory")
#else
#define RELAX() __asm__ __volatile__("" ::: "memory")
#endif

typedef struct {
  PyObject_HEAD
  pthread_t thread;
  pid_t owner; /* the calling thread's id: its mask is set through it (ESRCH once it ended) */
  cpu_set_t old_mask;
  int running, ready, status; /* shared with the spinner: atomic loads and stores */
  int cpu, started;
} AwakeObject;

/* The spinner: SCHED_IDLE first (glibc's thread attributes know only OTHER, FIFO and RR;
 * the system call takes it), its result reported, then spin until running is cleared. */
static void *spin(void *arg) {
  AwakeObject *a = (AwakeObject *)arg;
  struct sched_param none = {0};
  int err = pthread_setschedparam(pthread_self(), SCHED_IDLE, &none);
  __atomic_store_n(&a->status, err, __ATOMIC_RELAXED);
  __atomic_store_n(&a->ready, 1, __ATOMIC_RELEASE);
  if (err) return NULL;
  while (__atomic_load_n(&a->running, __ATOMIC_RELAXED)) RELAX();
  return NULL;
}

/* Stop the spinner (idempotent) and restore the owner thread's CPU mask. */
static void awake_stop(AwakeObject *a) {
  if (!a->started) return;
  __atomic_store_n(&a->running, 0, __ATOMIC_RELAXED);
  pthread_join(a->thread, NULL);
  sched_setaffinity(a->owner, sizeof(cpu_set_t), &a->old_mask);
  a->started = 0;
}

static void Awake_dealloc(AwakeObject *a) {
  awake_stop(a);
  Py_TYPE(a)->tp_free((PyObject *)a);
}

static PyObject *Awake_stop(AwakeObject *a, PyObject *noargs) {
  awake_stop(a);
  Py_RETURN_NONE;
}

static PyObject *Awake_cpu(AwakeObject *a, void *closure) { return PyLong_FromLong(a->cpu); }

static PyObject *Awake_running(AwakeObject *a, void *closure) {
  return PyBool_FromLong(a->started);
}

static PyMethodDef Awake_methods[] = {
    {"stop", (PyCFunction)Awake_stop, METH_NOARGS,
     "end the spinner and restore the calling thread's CPU mask (idempotent)"},
    {NULL, NULL, 0, NULL}};

static PyGetSetDef Awake_getset[] = {
    {"cpu", (getter)Awake_cpu, NULL, "the core kept awake (the loop thread is pinned to it)", NULL},
    {"running", (getter)Awake_running, NULL, "whether the spinner runs", NULL},
    {NULL, NULL, NULL, NULL, NULL}};

static PyTypeObject AwakeType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "nsctrl.Awake",
    .tp_basicsize = sizeof(AwakeObject),
    .tp_dealloc = (destructor)Awake_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_methods = Awake_methods,
    .tp_getset = Awake_getset,
    .tp_doc = "awake() -> Awake: the calling thread's core kept out of idle (csrc/awake.c)",
};

int nsctrl_awake_ready(void) { return PyType_Ready(&AwakeType); }

/* awake() -> Awake: pin the calling thread to its current core and spin there at SCHED_IDLE
 * until stop(). OSError (errno and the step that failed) when the system refuses; then
 * nothing is left running and the thread's CPU mask is as it was. */
PyObject *nsctrl_awake(PyObject *mod, PyObject *noargs) {
  AwakeObject *a = PyObject_New(AwakeObject, &AwakeType);
  if (!a) return NULL;
  memset((char *)a + sizeof(PyObject), 0, sizeof(AwakeObject) - sizeof(PyObject));
  const char *step = "sched_getcpu";
  int err = 0, cpu = sched_getcpu();
  cpu_set_t one;
  pthread_attr_t attr;
  struct sched_param none = {0};
  if (cpu < 0) {
    err = errno;
    goto fail;
  }
  a->cpu = cpu, a->owner = (pid_t)syscall(SYS_gettid), a->running = 1;
  step = "sched_getaffinity";
  if (sched_getaffinity(a->owner, sizeof(cpu_set_t), &a->old_mask)) {
    err = errno;
    goto fail;
  }
  CPU_ZERO(&one);
  CPU_SET(cpu, &one);
  step = "pthread_attr";
  if ((err = pthread_attr_init(&attr))) goto fail;
  /* explicitly SCHED_OTHER, not inherited: the caller may be SCHED_FIFO already */
  if (!(err = pthread_attr_setinheritsched(&attr, PTHREAD_EXPLICIT_SCHED)) &&
      !(err = pthread_attr_setschedpolicy(&attr, SCHED_OTHER)) &&
      !(err = pthread_attr_setschedparam(&attr, &none)) &&
      !(err = pthread_attr_setaffinity_np(&attr, sizeof(cpu_set_t), &one))) {
    step = "pthread_create";
    err = pthread_create(&a->thread, &attr, spin, a);
  }
  pthread_attr_destroy(&attr);
  if (err) goto fail;
  /* wait for the spinner's SCHED_IDLE (sleeping: it may need this core to get there) */
  while (!__atomic_load_n(&a->ready, __ATOMIC_ACQUIRE)) {
    struct timespec ts = {0, 20000};
    nanosleep(&ts, NULL);
  }
  step = "sched_setscheduler(SCHED_IDLE)";
  if (!(err = __atomic_load_n(&a->status, __ATOMIC_RELAXED))) {
    step = "sched_setaffinity";
    if (sched_setaffinity(a->owner, sizeof(cpu_set_t), &one)) err = errno;
  }
  if (err) {
    __atomic_store_n(&a->running, 0, __ATOMIC_RELAXED);
    pthread_join(a->thread, NULL);
    goto fail;
  }
  a->started = 1;
  return (PyObject *)a;
fail:
  Py_DECREF(a);
  return PyErr_Format(PyExc_OSError, "awake(): %s failed: %s", step, strerror(err));
}
