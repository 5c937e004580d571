// trocar::text::printable / quoted: outside text made one line of printable text.
#include "trocar/text/printable.hpp"

#include <gtest/gtest.h>

#include <string>

namespace {

using trocar::text::printable;
using trocar::text::quoted;
using namespace std::string_literals;

TEST(PrintableTest, EscapesNewlineAndCarriageReturnSoNoLineCanBeForged) {
  const std::string forged = "inj\n2026-12-16T17:00:00.000 critical FORGED LINE\rX";
  const std::string out = printable(forged);
  EXPECT_EQ(out, "inj\\n2026-12-16T17:00:00.000 critical FORGED LINE\\rX");
  EXPECT_EQ(out.find('\n'), std::string::npos);
  EXPECT_EQ(out.find('\r'), std::string::npos);
}

TEST(PrintableTest, EscapesEscTabAndEveryOtherControlByteAsHex) {
  EXPECT_EQ(printable("a\x1b[2Jb"), "a\\x1b[2Jb");
  EXPECT_EQ(printable("\t"), "\\t");
  EXPECT_EQ(printable("\x01\x07\x08\x0b\x0c\x1f"), "\\x01\\x07\\x08\\x0b\\x0c\\x1f");
  EXPECT_EQ(printable("nul\0here"s), "nul\\x00here");
  for (int c = 0; c < 0x20; ++c) {
    const std::string out = printable(std::string(1, static_cast<char>(c)));
    ASSERT_GE(out.size(), 2U) << c;
    EXPECT_EQ(out[0], '\\') << c;
    for (char o : out) EXPECT_GE(static_cast<unsigned char>(o), 0x20) << c;
  }
}

TEST(PrintableTest, EscapesDelAndTheBackslashItself) {
  EXPECT_EQ(printable("a\x7f"), "a\\x7f");
  // A literal "\n" (two characters) in the input must not read like an escaped newline.
  EXPECT_EQ(printable("a\\nb"), "a\\\\nb");
  EXPECT_EQ(printable("\\"), "\\\\");
}

TEST(PrintableTest, EscapesEveryByteOfInvalidUtf8) {
  EXPECT_EQ(printable("\xff"), "\\xff");
  EXPECT_EQ(printable("a\x80z"), "a\\x80z");                         // stray continuation byte
  EXPECT_EQ(printable("\xc3"), "\\xc3");                             // truncated 2-byte sequence
  EXPECT_EQ(printable("\xe2\x82"), "\\xe2\\x82");                    // truncated 3-byte sequence
  EXPECT_EQ(printable("\xc0\xaf"), "\\xc0\\xaf");                    // overlong '/'
  EXPECT_EQ(printable("\xe0\x80\xaf"), "\\xe0\\x80\\xaf");           // overlong, 3 bytes
  EXPECT_EQ(printable("\xed\xa0\x80"), "\\xed\\xa0\\x80");           // surrogate U+D800
  EXPECT_EQ(printable("\xf4\x90\x80\x80"), "\\xf4\\x90\\x80\\x80");  // > U+10FFFF
  EXPECT_EQ(printable("\xc3\x1b"), "\\xc3\\x1b");  // a lead byte cannot swallow ESC
}

TEST(PrintableTest, KeepsPrintableAsciiAndValidUtf8) {
  const std::string ascii = "traj-host-1234-7 joint_10 ~!@#$%^&*()_+{}|:\"<>?'`";
  EXPECT_EQ(printable(ascii), ascii);
  const std::string utf8 =
      "θ_d \xc3\xa9t\xc3\xa9 \xe6\x97\xa5\xe6\x9c\xac \xf0\x9f\xa4\x96 \xe2\x82\xac";
  EXPECT_EQ(printable(utf8), utf8);
  EXPECT_EQ(printable(""), "");
}

TEST(PrintableTest, EscapesC1ControlsLineSeparatorsAndBidiOverrides) {
  EXPECT_EQ(printable("a\xc2\x9b"
                      "2Jb"),
            "a\\u{009b}2Jb");                             // U+009B, CSI on many terminals
  EXPECT_EQ(printable("\xc2\x85"), "\\u{0085}");          // NEL
  EXPECT_EQ(printable("\xe2\x80\xa8"), "\\u{2028}");      // line separator
  EXPECT_EQ(printable("x\xe2\x80\xaey"), "x\\u{202e}y");  // right-to-left override
  EXPECT_EQ(printable("\xe2\x81\xa6"), "\\u{2066}");      // left-to-right isolate
  EXPECT_EQ(printable("\xc2\xa0"), "\xc2\xa0");           // U+00A0 is printable: kept
}

TEST(PrintableTest, QuotedWrapsInSingleQuotesAndEscapesAQuoteInside) {
  EXPECT_EQ(quoted("arm0"), "'arm0'");
  EXPECT_EQ(quoted("it's"), "'it\\'s'");
  EXPECT_EQ(quoted("a\nb"), "'a\\nb'");
  EXPECT_EQ(quoted(""), "''");
}

}  // namespace
