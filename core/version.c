/* version.c - which build of elm this is (elm.h: elm_build_id). */
#include "elm.h"
#include "build_id.h"   /* ELM_BUILD_ID, written by the Makefile from the sources */

const char *elm_build_id(void)
{
    return ELM_BUILD_ID;
}
