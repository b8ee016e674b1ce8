/* placeholder: replaced by the math unit tests */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>
#include "fsw_math.h"
static void test_identity(void **s) { (void)s; fsw_quat_t q = fsw_quat_identity(); assert_true(q.w == 1.0f); }
int main(void) { const struct CMUnitTest t[] = { cmocka_unit_test(test_identity) }; return cmocka_run_group_tests(t, NULL, NULL); }
