// The drive's SDO server and object dictionary against the golden frames of docs/canopen.md
// §3.1 and the CiA 301 abort codes, one cause each.
#include "sim/can/emulator_test_support.h"

namespace torquelab::can::emulator::test {
namespace {

TEST(DriveSdo, GoldenVectorsNode2) {
  DriveConfig c = node_config(2);
  c.vendor_id = 4;
  Bench b(c);
  EXPECT_EQ(b.sdo("602#4018100100000000"), "582#4318100104000000");
  EXPECT_EQ(b.sdo("602#2B171000A00F0000"), "582#6017100000000000");
  EXPECT_EQ(b.node.od().get(0x1017, 0), 4000);
}

TEST(DriveSdo, GoldenVectorsNode5) {
  Bench b(node_config(5));
  EXPECT_EQ(b.sdo("605#4000100000000000"), "585#4300100092010200");
  EXPECT_EQ(b.sdo("605#4076600080020000").substr(0, 4), "585#");  // any upload request form
  EXPECT_EQ(b.sdo("605#4076600000000000"), "585#4376600080020000");
  EXPECT_EQ(b.sdo("605#2F6060000A000000"), "585#6060600000000000");
  EXPECT_EQ(b.sdo("605#4061600000000000"), "585#4F6160000A000000");
  EXPECT_EQ(b.sdo("605#2B17100064000000"), "585#6017100000000000");
  EXPECT_EQ(b.sdo("605#23161001C8000100"), "585#6016100100000000");
  EXPECT_EQ(b.sdo("605#2FC2600101000000"), "585#60C2600100000000");
  EXPECT_EQ(b.sdo("605#2FC26002FD000000"), "585#60C2600200000000");
  EXPECT_EQ(b.sdo("605#2B07600003000000"), "585#6007600000000000");
  EXPECT_EQ(b.node.od().get(0x60C2, 2), -3);
  EXPECT_EQ(b.node.od().get(0x1016, 1), (1 << 16) | 200);
}

TEST(DriveSdo, StatuswordGoldenInOperationEnabled) {
  // Enabled through SDO writes of the controlword in pre-operational, latched at SYNC; mode 0,
  // so bit 12 (CST target followed) is clear: the §3.1 value 0x0237.
  Bench b(node_config(5));
  EXPECT_EQ(b.sdo("605#4041600000000000"), "585#4B41600050020000");  // 0x0250 switch on disabled
  for (const char* cw : {"605#2B40600006000000", "605#2B40600007000000", "605#2B4060000F000000"}) {
    EXPECT_EQ(b.sdo(cw), "585#6040600000000000");
    EXPECT_TRUE(b.sync().empty());  // pre-operational: no PDOs
  }
  EXPECT_EQ(b.sdo("605#4041600000000000"), "585#4B41600037020000");
}

TEST(DriveSdo, AbortCodesOneCauseEach) {
  Bench b(node_config(5));
  // object does not exist
  EXPECT_EQ(b.sdo("605#4000200000000000"), "585#8000200000000206");
  // sub-index does not exist (golden)
  EXPECT_EQ(b.sdo("605#4060600100000000"), "585#8060600111000906");
  EXPECT_EQ(b.sdo("605#4060600000000000").substr(0, 6), "585#4F");
  EXPECT_EQ(b.sdo("605#2F60600100000000"), "585#8060600111000906");
  // write to a read-only / constant object
  EXPECT_EQ(b.sdo("605#2B41600006000000"), "585#8041600002000106");
  EXPECT_EQ(b.sdo("605#2300100000000000"), "585#8000100002000106");
  // length: 2 bytes into INTEGER8, 1 byte into UNSIGNED16, segmented initiate of 8 bytes
  EXPECT_EQ(b.sdo("605#2B6060000A000000"), "585#8060600012000706");
  EXPECT_EQ(b.sdo("605#2F17100064000000"), "585#8017100013000706");
  EXPECT_EQ(b.sdo("605#2117100008000000"), "585#8017100012000706");
  // value range: 0x6007 is 0..3, 0x1600:00 is 0..8
  EXPECT_EQ(b.sdo("605#2B07600004000000"), "585#8007600031000906");
  EXPECT_EQ(b.sdo("605#2B076000FFFF0000"), "585#8007600032000906");
  EXPECT_EQ(b.sdo("605#2F00160009000000"), "585#8000160031000906");
  // invalid value: CSP (8) is not a supported mode
  EXPECT_EQ(b.sdo("605#2F60600008000000"), "585#8060600030000906");
  // size not indicated (0x22) takes the length from the OD type
  EXPECT_EQ(b.sdo("605#226060000A000000"), "585#6060600000000000");
  // command specifier: upload segment without a transfer, ccs 7
  EXPECT_EQ(b.sdo("605#6000000000000000"), "585#8000000001000405");
  EXPECT_EQ(b.sdo("605#E000100000000000"), "585#8000100001000405");
  // a client abort gets no answer; DLC ≠ 8 is ignored
  EXPECT_EQ(b.sdo("605#8060600000000405"), "");
  EXPECT_EQ(b.sdo("605#40416000"), "");
  // another node's SDO is not ours
  EXPECT_EQ(b.sdo("606#4000100000000000"), "");
}

TEST(DriveSdo, PdoMappingAborts) {
  Bench b(node_config(5));
  // TPDO1 is valid after reset: its mapping cannot change (golden 0x08000022)
  EXPECT_EQ(b.sdo("605#23001A0110004160"), "585#80001A0122000008");
  EXPECT_EQ(b.sdo("605#2F001A0000000000"), "585#80001A0022000008");
  // a valid PDO's CAN-ID cannot change
  EXPECT_EQ(b.sdo("605#2300180186010000"), "585#8000180130000906");
  // disable, then sub0 must be 0 before an entry changes
  EXPECT_EQ(b.sdo("605#2300180185010080"), "585#6000180100000000");
  EXPECT_EQ(b.sdo("605#23001A0110004160"), "585#80001A0122000008");
  EXPECT_EQ(b.sdo("605#2F001A0000000000"), "585#60001A0000000000");
  // not mappable: rated torque 0x6076; wrong bit length for the statusword
  EXPECT_EQ(b.sdo("605#23001A0120007660"), "585#80001A0141000406");
  EXPECT_EQ(b.sdo("605#23001A0120004160"), "585#80001A0141000406");
  // mapped object that does not exist
  EXPECT_EQ(b.sdo("605#23001A0110000020"), "585#80001A0100000206");
  // three 32-bit objects exceed 64 bit: refused when the count is set
  for (const char* e : {"605#23001A0120006460", "605#23001A0220006C60", "605#23001A0320006360"})
    EXPECT_EQ(b.sdo(e).substr(0, 6), "585#60");
  EXPECT_EQ(b.sdo("605#2F001A0003000000"), "585#80001A0042000406");
  // an RPDO takes only objects the master writes: statusword refused
  EXPECT_EQ(b.sdo("605#2300140105020080"), "585#6000140100000000");
  EXPECT_EQ(b.sdo("605#2F00160000000000"), "585#6000160000000000");
  EXPECT_EQ(b.sdo("605#2300160110004160"), "585#8000160141000406");
  // RTR-only transmission type
  EXPECT_EQ(b.sdo("605#2F001802FC000000"), "585#8000180230000906");
}

TEST(DriveSdo, RemapSequenceOfReferenceAccepted) {
  Bench b(node_config(5));
  const char* steps[] = {"605#2300180185010080", "605#2F001A0000000000", "605#23001A0110004160", "605#23001A0220006460",
                         "605#23001A0310007760", "605#2F001A0003000000", "605#2F00180201000000", "605#2300180185010000",
                         "605#2300140105020080", "605#2F00160000000000", "605#2300160110004060", "605#2300160210007160",
                         "605#2F00160002000000", "605#2F00140201000000", "605#2300140105020000"};
  for (const char* s : steps) {
    const std::string rq = s;
    // download response: 60, echoed index and sub-index, zero data
    EXPECT_EQ(b.sdo(rq), "585#60" + rq.substr(6, 6) + "00000000") << rq;
  }
  EXPECT_EQ(b.node.od().get(0x1A00, 0), 3);
  EXPECT_EQ(b.node.od().get(0x1A00, 2), 0x60640020);
  EXPECT_EQ(b.node.od().get(0x1600, 2), 0x60710010);
}

TEST(DriveSdo, NoSdoWhenStopped) {
  Bench b(node_config(5));
  EXPECT_TRUE(b.send("000#0205").empty());
  EXPECT_EQ(b.node.nmt_state(), canopen::NmtState::Stopped);
  EXPECT_EQ(b.sdo("605#4000100000000000"), "");
  b.send("000#8005");
  EXPECT_EQ(b.sdo("605#4000100000000000"), "585#4300100092010200");
}

}  // namespace
}  // namespace torquelab::can::emulator::test
